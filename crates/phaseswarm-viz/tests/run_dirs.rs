//! The drivers over run directories — the animation ([`phaseswarm_viz::animate`]), the viewer
//! page ([`phaseswarm_viz::viewer`]) and the MCAP export ([`phaseswarm_viz::export`]) — on a real
//! run directory (the built-in narrow passage, 200 s, made once per test process under
//! `CARGO_TARGET_TMPDIR`), and on damaged copies of it.

use phaseswarm_testkit::files::names as files;
use phaseswarm_viz::animate::{AnimateOptions, parse_size, render_animation};
use phaseswarm_viz::export::export_mcap;
use phaseswarm_viz::mcap::Profile;
use phaseswarm_viz::viewer::{write_viewer, write_viewer_with};
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tempfile::TempDir;

/// The error of `r`, with every needle in its message (chain included).
fn bad<T>(r: phaseswarm_runs::Result<T>, needles: &[&str]) -> String {
    phaseswarm_testkit::err_naming(r, needles)
}

/// The default options with `f` applied.
fn opts(f: impl FnOnce(&mut AnimateOptions)) -> AnimateOptions {
    let mut o = AnimateOptions::default();
    f(&mut o);
    o
}

fn gif_to(run: &Path, out: &Path, o: &AnimateOptions) -> phaseswarm_runs::Result<()> {
    render_animation(run, out, o).map(|_| ())
}

/// The built-in narrow passage (cbf-cos, 200 s), run once.
fn narrow_passage() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        // Directories of earlier test processes (an hour old) go.
        for e in fs::read_dir(tmp).into_iter().flatten().flatten() {
            let old = e
                .metadata()
                .and_then(|m| m.modified())
                .map(|t| t.elapsed().unwrap_or_default().as_secs() > 3600)
                .unwrap_or(false);
            if old
                && e.file_name()
                    .to_string_lossy()
                    .starts_with("animate-view-np-")
            {
                let _ = fs::remove_dir_all(e.path());
            }
        }
        let dir = tmp.join(format!("animate-view-np-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let spec = phaseswarm_scenario::builtin_narrow_passage_spec();
        let s = spec.resolve().unwrap();
        let sel = phaseswarm_runs::output::OutputSelection { trajectories: true };
        phaseswarm_runs::output::run_to_dir(&s, spec.jitter, &dir, sel, false, 1).unwrap();
        dir
    })
}

/// A private copy of the narrow-passage run directory (only its four files).
fn copy_run(tmp: &TempDir, name: &str) -> PathBuf {
    let dst = tmp.path().join(name);
    fs::create_dir_all(&dst).unwrap();
    for f in [
        "summary.json",
        "series.csv",
        "trajectories.csv",
        "scenario.resolved.toml",
    ] {
        fs::copy(narrow_passage().join(f), dst.join(f)).unwrap();
    }
    dst
}

/// Nothing but the run's own files is in `dir` (no output, no partial file).
fn assert_only_run_files(dir: &Path) {
    for f in files(dir) {
        assert!(
            [
                "summary.json",
                "series.csv",
                "trajectories.csv",
                "scenario.resolved.toml"
            ]
            .contains(&f.as_str()),
            "unexpected file {f} in {}",
            dir.display()
        );
    }
}

/// The JSON embedded in a viewer page.
fn page_data(html: &str) -> Value {
    let start = html
        .find(r#"<script type="application/json" id="run-data">"#)
        .expect("data element");
    let rest = &html[start..];
    let open = rest.find('>').unwrap() + 1;
    let close = rest.find("</script>").unwrap();
    serde_json::from_str(&rest[open..close]).expect("the embedded data is JSON")
}

fn gif_frames(path: &Path) -> (u16, u16, usize, u64) {
    let mut opt = gif::DecodeOptions::new();
    opt.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opt.read_info(fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width(), d.height());
    let (mut n, mut delay) = (0, 0u64);
    while let Some(f) = d.read_next_frame().unwrap() {
        n += 1;
        delay += u64::from(f.delay);
    }
    (w, h, n, delay)
}

// ---------------------------------------------------------------------------------------------
// animate

#[test]
fn animate_writes_the_narrow_passage_gif_into_the_run_directory() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let gif = run.join("animation.gif");
    let r = render_animation(&run, &gif, &AnimateOptions::default()).unwrap();
    assert_eq!(r.frames, 301);
    let bytes = fs::metadata(&gif).unwrap().len();
    assert_eq!(bytes, r.bytes);
    assert!(bytes <= 8_000_000, "{bytes} bytes");
    // 200 s at 10× and 15 fps: 301 frames, 20 s (delays alternate 7 and 6 cs) plus the hold.
    let (w, h, n, delay) = gif_frames(&gif);
    assert_eq!((w, h, n), (720, 600, 301));
    assert!((2000..=2200).contains(&delay), "{delay} cs");
    assert_eq!(files(&run).len(), 5, "{:?}", files(&run));
}

#[test]
fn animate_honours_fps_speed_size_and_writes_png_stills() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let gif = tmp.path().join("small.gif");
    let o = opts(|o| {
        o.fps = 5.0;
        o.speed = 50.0;
        o.size = parse_size("320x240").unwrap();
    });
    gif_to(&run, &gif, &o).unwrap();
    let (w, h, n, _) = gif_frames(&gif);
    assert_eq!((w, h, n), (320, 240, 21));

    let png = tmp.path().join("frame.png");
    let r = render_animation(&run, &png, &opts(|o| o.at = Some(60.0))).unwrap();
    assert_eq!(r.path, png);
    let b = fs::read(&png).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(b[16..20].try_into().unwrap()), 720);
    assert_eq!(u32::from_be_bytes(b[20..24].try_into().unwrap()), 600);
    assert_eq!(files(tmp.path()), ["frame.png", "run", "small.gif"]);
}

#[test]
fn animate_rejects_bad_settings_and_writes_nothing() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let gif = run.join("animation.gif");
    let r = &run;
    bad(gif_to(r, &gif, &opts(|o| o.fps = 0.0)), &["--fps", "> 0"]);
    bad(
        gif_to(r, &gif, &opts(|o| o.fps = 60.0)),
        &["--fps", "<= 50", "GIF"],
    );
    bad(gif_to(r, &gif, &opts(|o| o.fps = f64::NAN)), &["--fps"]);
    bad(
        gif_to(r, &gif, &opts(|o| o.speed = -1.0)),
        &["--speed", "> 0"],
    );
    bad(
        gif_to(r, &gif, &opts(|o| o.size = (10, 10))),
        &["--size", "out of range"],
    );
    bad(parse_size("big"), &["--size", "WIDTHxHEIGHT"]);
    bad(
        gif_to(r, &gif, &opts(|o| o.at = Some(5.0))),
        &["--at", ".png"],
    );
    let avi = tmp.path().join("a.avi");
    bad(
        gif_to(r, &avi, &AnimateOptions::default()),
        &[".gif, .mp4 or .png"],
    );
    let nodir = tmp.path().join("nope").join("a.gif");
    bad(
        gif_to(r, &nodir, &AnimateOptions::default()),
        &["does not exist"],
    );
    // Too many frames for the recording.
    bad(
        gif_to(r, &gif, &opts(|o| o.speed = 0.01)),
        &["frames", "raise the speed"],
    );
    // An output that is a directory.
    let dir = tmp.path().join("d.gif");
    fs::create_dir(&dir).unwrap();
    bad(
        gif_to(r, &dir, &AnimateOptions::default()),
        &["is a directory"],
    );
    bad(write_viewer(r, &dir), &["is a directory"]);
    bad(export_mcap(r, &dir, Profile::Foxglove), &["is a directory"]);
    let nodir = tmp.path().join("nope").join("a.mcap");
    bad(
        export_mcap(r, &nodir, Profile::Foxglove),
        &["does not exist"],
    );
    fs::remove_dir(&dir).unwrap();
    assert_only_run_files(&run);
    assert_eq!(files(tmp.path()), ["run"]);
}

#[test]
fn animate_mp4_through_ffmpeg_when_it_is_installed() {
    let found = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join("ffmpeg").is_file()))
        .unwrap_or(false);
    if !found {
        eprintln!("ffmpeg is not on PATH: the MP4 path is not exercised");
        return;
    }
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let mp4 = tmp.path().join("a.mp4");
    let o = opts(|o| {
        o.speed = 40.0;
        o.size = (321, 241);
    });
    gif_to(&run, &mp4, &o).unwrap();
    let b = fs::read(&mp4).unwrap();
    assert!(b.len() > 1000 && &b[4..8] == b"ftyp", "not an MP4");
    assert_eq!(files(tmp.path()), ["a.mp4", "run"]);
}

// ---------------------------------------------------------------------------------------------
// Bad run directories (every driver)

/// Every driver reading a run directory fails on `dir` with every needle, and leaves no file
/// in `dir`.
fn both_reject(dir: &Path, needles: &[&str]) {
    let out = |n: &str| dir.join(n);
    bad(
        gif_to(dir, &out("animation.gif"), &AnimateOptions::default()),
        needles,
    );
    bad(write_viewer(dir, &out("viewer.html")), needles);
    bad(
        export_mcap(dir, &out("foxglove.mcap"), Profile::Foxglove),
        needles,
    );
    bad(export_mcap(dir, &out("ros2.mcap"), Profile::Ros2), needles);
    if dir.is_dir() {
        assert_only_run_files(dir);
    }
}

#[test]
fn missing_incomplete_and_foreign_run_directories_are_rejected() {
    let tmp = TempDir::new().unwrap();
    both_reject(
        &tmp.path().join("nowhere"),
        &["run directory", "nowhere does not exist"],
    );

    let empty = tmp.path().join("empty");
    fs::create_dir(&empty).unwrap();
    both_reject(
        &empty,
        &["missing summary.json, series.csv, trajectories.csv, scenario.resolved.toml"],
    );

    let no_traj = copy_run(&tmp, "no-traj");
    fs::remove_file(no_traj.join("trajectories.csv")).unwrap();
    both_reject(&no_traj, &["missing trajectories.csv", "--no-trajectories"]);

    let other = copy_run(&tmp, "other-version");
    let s = fs::read_to_string(other.join("summary.json")).unwrap();
    let v = env!("CARGO_PKG_VERSION");
    fs::write(
        other.join("summary.json"),
        s.replace(&format!("\"version\": \"{v}\""), "\"version\": \"9.3.0\""),
    )
    .unwrap();
    both_reject(&other, &["summary.json", "9.3.0", v]);

    let unversioned = copy_run(&tmp, "unversioned");
    let mut j: Value =
        serde_json::from_str(&fs::read_to_string(unversioned.join("summary.json")).unwrap())
            .unwrap();
    j.as_object_mut().unwrap().remove("version");
    fs::write(unversioned.join("summary.json"), j.to_string()).unwrap();
    both_reject(&unversioned, &["no `version` field"]);

    let not_json = copy_run(&tmp, "not-json");
    fs::write(not_json.join("summary.json"), "{ nope").unwrap();
    both_reject(&not_json, &["summary.json", "not valid JSON"]);
}

#[test]
fn damaged_csv_files_are_rejected_with_file_and_line() {
    let tmp = TempDir::new().unwrap();
    let traj = |dir: &Path| dir.join("trajectories.csv");

    // Cut short in the middle of a frame.
    let cut = copy_run(&tmp, "cut");
    let text = fs::read_to_string(traj(&cut)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    fs::write(traj(&cut), lines[..lines.len() - 7].join("\n") + "\n").unwrap();
    both_reject(&cut, &["trajectories.csv", "cut short"]);

    // A value that is not a number: the line and the column are named.
    let garbage = copy_run(&tmp, "garbage");
    let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let mut cells: Vec<&str> = lines[42].split(',').collect();
    cells[3] = "abc";
    l[42] = cells.join(",");
    fs::write(traj(&garbage), l.join("\n") + "\n").unwrap();
    both_reject(&garbage, &["trajectories.csv:43", "column `x`", "`abc`"]);

    // A header from some other program.
    let header = copy_run(&tmp, "header");
    fs::write(
        traj(&header),
        text.replacen("t,robot,role", "time,id,role", 1),
    )
    .unwrap();
    both_reject(&header, &["trajectories.csv:1", "header"]);

    // The scenario does not load.
    let scen = copy_run(&tmp, "scenario");
    fs::write(scen.join("scenario.resolved.toml"), "version = 1\n").unwrap();
    both_reject(&scen, &["scenario.resolved.toml"]);

    // A series with a broken line (only `view` reads the series).
    let series = copy_run(&tmp, "series");
    let s = fs::read_to_string(series.join("series.csv")).unwrap();
    fs::write(
        series.join("series.csv"),
        s.replacen("\n0.2,", "\n0.2,x", 1),
    )
    .unwrap();
    bad(
        write_viewer(&series, &series.join("viewer.html")),
        &["series.csv:3"],
    );
    bad(
        export_mcap(&series, &series.join("foxglove.mcap"), Profile::Foxglove),
        &["series.csv:3"],
    );
    assert_only_run_files(&series);
}

// ---------------------------------------------------------------------------------------------
// view

#[test]
fn view_writes_one_self_contained_page() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let page = run.join("viewer.html");
    let r = write_viewer(&run, &page).unwrap();
    assert_eq!((r.frames, r.downsampled), ((1001, 1001), false));
    let html = fs::read_to_string(&page).unwrap();
    assert!(html.len() <= 5_000_000, "{} bytes", html.len());
    // No network: nothing refers to another resource, and the CSP forbids fetching anything.
    for needle in ["http://", "https://", "src=", "<link", "@import", "url("] {
        assert!(!html.contains(needle), "the page contains `{needle}`");
    }
    assert!(html.contains("Content-Security-Policy") && html.contains("default-src 'none'"));
    assert!(!html.contains("@PHASESWARM_"), "a template marker was left");
    for id in [
        "id=\"field\"",
        "id=\"play\"",
        "id=\"timeline\"",
        "id=\"speed\"",
        "id=\"show-phase\"",
        "id=\"show-discs\"",
        "id=\"show-links\"",
        "id=\"show-heading\"",
        "id=\"plot-min-distance\"",
        "id=\"plot-center\"",
        "id=\"plot-speed\"",
        "id=\"details\"",
    ] {
        assert!(html.contains(id), "the page has no {id}");
    }
    let d = page_data(&html);
    assert_eq!(d["format"], 1);
    assert_eq!(d["frames"]["count"], 1001);
    assert_eq!(d["frames"]["robots"], 20);
    assert!(d["downsampling"].is_null());
    assert_eq!(d["params"]["r_s"], 0.8);
    assert_eq!(d["scene"]["obstacles"].as_array().unwrap().len(), 6);
    // 1001 frames × 20 robots × 4 bytes, base64.
    assert_eq!(
        d["frames"]["x"].as_str().unwrap().len(),
        (1001usize * 20 * 4).div_ceil(3) * 4
    );
    assert_eq!(files(&run).len(), 5);

    let elsewhere = tmp.path().join("v.html");
    write_viewer(&run, &elsewhere).unwrap();
    assert_eq!(
        fs::read_to_string(&elsewhere).unwrap(),
        html,
        "deterministic"
    );
}

#[test]
fn view_downsamples_large_runs_and_says_so() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let page = tmp.path().join("small.html");
    let r = write_viewer_with(&run, &page, 5000).unwrap();
    assert!(r.downsampled);
    let html = fs::read_to_string(&page).unwrap();
    let d = page_data(&html);
    let (f, n) = (
        d["frames"]["count"].as_u64().unwrap(),
        d["frames"]["robots"].as_u64().unwrap(),
    );
    assert!(f * n <= 5000, "{f} frames × {n} robots");
    let ids: Vec<u64> = d["frames"]["ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert!(ids.contains(&0), "the leader is kept: {ids:?}");
    let msg = d["downsampling"]["message"].as_str().unwrap();
    assert!(
        msg.contains("down-sampled") && msg.contains("of the 20 robots"),
        "{msg}"
    );

    // Frames only: enough room for all robots at a coarser step.
    write_viewer_with(&run, &page, 12020).unwrap();
    let d = page_data(&fs::read_to_string(&page).unwrap());
    assert_eq!(d["frames"]["robots"], 20);
    assert_eq!(d["frames"]["count"], 501);
    let msg = d["downsampling"]["message"].as_str().unwrap();
    assert!(msg.contains("one recorded frame in 2"), "{msg}");
}

#[test]
fn a_run_stopped_by_a_non_finite_state_is_shown_up_to_its_last_finite_frame() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let traj = run.join("trajectories.csv");
    let mut text = fs::read_to_string(&traj).unwrap();
    // One more frame whose robot 0 has no position (written as empty cells).
    text.push_str("200.2,0,leader,,,0,0,1,0,0,solved\n");
    fs::write(&traj, text).unwrap();
    write_viewer(&run, &run.join("viewer.html")).unwrap();
    let d = page_data(&fs::read_to_string(run.join("viewer.html")).unwrap());
    assert_eq!(d["frames"]["count"], 1001);
    let o = opts(|o| {
        o.speed = 100.0;
        o.fps = 2.0;
    });
    gif_to(&run, &run.join("animation.gif"), &o).unwrap();
}

// ---------------------------------------------------------------------------------------------
// export

#[test]
fn export_writes_mcap_files_with_one_message_per_frame() {
    let tmp = TempDir::new().unwrap();
    let run = copy_run(&tmp, "run");
    let frames = fs::read_to_string(run.join("trajectories.csv"))
        .unwrap()
        .lines()
        .filter(|l| l.split(',').nth(1) == Some("0"))
        .count();
    let rows = fs::read_to_string(run.join("series.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    let topic =
        |r: &phaseswarm_viz::mcap::McapReport, t: &str| r.topics.iter().any(|(n, _)| n == t);
    let (r, _) = export_mcap(&run, &run.join("foxglove.mcap"), Profile::Foxglove).unwrap();
    assert!(topic(&r, "/scene"));
    let (r, _) = export_mcap(&run, &run.join("ros2.mcap"), Profile::Ros2).unwrap();
    assert!(topic(&r, "/markers"));
    let elsewhere = tmp.path().join("x.mcap");
    export_mcap(&run, &elsewhere, Profile::Foxglove).unwrap();
    assert_eq!(
        fs::read(&elsewhere).unwrap(),
        fs::read(run.join("foxglove.mcap")).unwrap()
    );
    for (file, topics) in [
        (
            "foxglove.mcap",
            &["/scene", "/scene/static", "/robots", "/tf", "/series"][..],
        ),
        ("ros2.mcap", &["/markers", "/poses"][..]),
    ] {
        let bytes = fs::read(run.join(file)).unwrap();
        assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "{file}: MCAP magic");
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.unwrap();
        for t in topics {
            let (id, _) = summary
                .channels
                .iter()
                .find(|(_, c)| c.topic == *t)
                .unwrap_or_else(|| panic!("{file}: no channel {t}"));
            let n = stats.channel_message_counts[id] as usize;
            assert_eq!(n, if *t == "/series" { rows } else { frames }, "{file} {t}");
        }
    }
    let mut names = files(&run);
    names.retain(|f| f.ends_with(".mcap"));
    assert_eq!(names, ["foxglove.mcap", "ros2.mcap"]);
}
