//! The viewer of a run directory (`phaseswarm view RUN_DIR`): one self-contained HTML page that
//! plays a run.
//!
//! The page (template, styles and script in `assets/`, embedded in the binary) carries the run
//! as JSON inside a `<script type="application/json">` element — the scene, the recorded frames
//! as base64 little-endian `Float32Array`s (positions, velocities, phases, inputs; QP outcomes as
//! bytes), the series and the summary — and needs no network: its Content-Security-Policy
//! forbids every fetch. What the page shows and how to drive it is in `docs/viewer.md`.
//!
//! Large runs are down-sampled to keep the page under [`MAX_PAGE_BYTES`]: at most
//! [`MAX_SAMPLES`] robot samples (frames × robots) are embedded — first by keeping every k-th
//! recorded frame (down to [`MIN_FRAMES`] frames), then by keeping an evenly spread subset of the
//! robots (the leader always among them) — and the series at most [`MAX_SERIES_ROWS`] rows
//! (minimum columns as minima over each bucket). The page says when it did so.

use phaseswarm_core::{Frame, Obstacle, QpTag, SeriesRow};
use phaseswarm_runs::rundir::{FrameSelection, RunDir};
use phaseswarm_runs::{Context, Result, bad};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// Most robot samples (recorded frames × robots) one page embeds: about 39 bytes each, so
/// about 16 MB.
pub const MAX_SAMPLES: usize = 400_000;
/// Fewest frames kept before robots are dropped instead.
pub const MIN_FRAMES: usize = 600;
/// Most rows of the series one page embeds.
pub const MAX_SERIES_ROWS: usize = 20_000;
/// Largest page written (bytes).
pub const MAX_PAGE_BYTES: usize = 20_000_000;

const TEMPLATE: &str = include_str!("../assets/viewer.html");
const CSS: &str = include_str!("../assets/viewer.css");
const SCRIPT: &str = include_str!("../assets/viewer.js");

/// What [`write_viewer`] wrote.
#[derive(Debug, Clone)]
pub struct ViewerReport {
    /// The page.
    pub path: PathBuf,
    /// Its size (bytes).
    pub bytes: usize,
    /// Frames recorded in the run, and embedded.
    pub frames: (usize, usize),
    /// Robots in the run, and embedded.
    pub robots: (usize, usize),
    /// Whether anything was down-sampled.
    pub downsampled: bool,
}

/// Which frames and robots go into the page.
#[derive(Debug, Clone, PartialEq)]
struct Plan {
    stride: usize,
    robots: Option<Vec<usize>>,
}

/// Keep every `stride`-th of `frames` recorded frames (plus the last), and all `n` robots or a
/// subset holding `leader`, so that kept frames × kept robots ≤ `budget`.
fn plan(frames: usize, n: usize, leader: usize, budget: usize) -> Plan {
    let frames = frames.max(1);
    let n = n.max(1);
    if frames * n <= budget {
        return Plan {
            stride: 1,
            robots: None,
        };
    }
    // Kept frames for a stride s: ceil(frames / s), plus possibly the last one.
    let kept = |s: usize| frames.div_ceil(s) + 1;
    let min_frames = frames.min(MIN_FRAMES);
    if min_frames * n <= budget {
        let per = (budget / n).max(2) - 1;
        let mut stride = frames.div_ceil(per).max(2);
        while kept(stride) * n > budget {
            stride += 1;
        }
        return Plan {
            stride,
            robots: None,
        };
    }
    let stride = frames.div_ceil(min_frames.max(2) - 1).max(1);
    let m = (budget / kept(stride)).clamp(1, n);
    let others: Vec<usize> = (0..n).filter(|&i| i != leader).collect();
    let mut ids = vec![leader];
    if m > 1 {
        let k = m - 1;
        for j in 0..k {
            let pos = if k == 1 {
                0
            } else {
                j * (others.len() - 1) / (k - 1)
            };
            ids.push(others[pos]);
        }
    }
    ids.sort_unstable();
    ids.dedup();
    Plan {
        stride,
        robots: Some(ids),
    }
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let v = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        s.push(A[(v >> 18) as usize & 63] as char);
        s.push(A[(v >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            A[(v >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            A[v as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

fn b64_f32(values: impl Iterator<Item = f64>) -> String {
    let mut b = Vec::new();
    for v in values {
        b.extend_from_slice(&(v as f32).to_le_bytes());
    }
    base64(&b)
}

fn b64_f64(values: impl Iterator<Item = f64>) -> String {
    let mut b = Vec::new();
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    base64(&b)
}

/// At most `max` rows: the first row of each bucket, with the minimum columns the minima over
/// the bucket; the last row always kept.
fn thin_series(rows: &[SeriesRow], max: usize) -> Vec<SeriesRow> {
    if rows.len() <= max {
        return rows.to_vec();
    }
    let bucket = rows.len().div_ceil(max.max(2) - 1);
    let nan_min = |a: f64, b: f64| if a.is_nan() || b < a { b } else { a };
    let mut out: Vec<SeriesRow> = rows
        .chunks(bucket)
        .map(|c| {
            let mut r = c[0];
            for x in &c[1..] {
                r.min_pair_distance = nan_min(r.min_pair_distance, x.min_pair_distance);
                r.min_obstacle_clearance =
                    nan_min(r.min_obstacle_clearance, x.min_obstacle_clearance);
            }
            r
        })
        .collect();
    let last = rows[rows.len() - 1];
    if out.last().map(|r| r.t) != Some(last.t) {
        out.push(last);
    }
    out
}

/// `[lo, hi]` of the phases relative to the leader over the frames (width 1 around the value if
/// degenerate), as the GIF's colour bar.
fn phase_scale(frames: &[Frame]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for f in frames {
        let lead = f.robots[f.leader].phase;
        for r in &f.robots {
            let v = r.phase - lead;
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-0.5, 0.5);
    }
    if hi - lo < 1e-9 * (1.0 + lo.abs().max(hi.abs())) {
        let mid = 0.5 * (lo + hi);
        return (mid - 0.5, mid + 0.5);
    }
    (lo, hi)
}

fn point(p: phaseswarm_core::Vec2) -> Value {
    json!([p.x, p.y])
}

fn obstacle(o: &Obstacle) -> Value {
    match o {
        Obstacle::Rect { min, max } => {
            json!({"type": "rect", "min": point(*min), "max": point(*max)})
        }
        Obstacle::Polygon { vertices } => json!({
            "type": "polygon",
            "vertices": vertices.iter().map(|v| point(*v)).collect::<Vec<_>>(),
        }),
        Obstacle::Circle { center, radius } => {
            json!({"type": "circle", "center": point(*center), "radius": radius})
        }
        Obstacle::Segment { a, b } => json!({"type": "segment", "a": point(*a), "b": point(*b)}),
    }
}

/// `v` with `d` decimals, or `none` when it is null or not a number.
fn num(v: Option<&Value>, d: usize, unit: &str) -> String {
    match v.and_then(Value::as_f64) {
        Some(x) => format!("{x:.d$} {unit}").trim_end().to_string(),
        None => "none".into(),
    }
}

fn summary_rows(run: &RunDir) -> Vec<(String, String)> {
    let s = &run.json;
    let g = |k: &str| s.get(k);
    let text = |k: &str| {
        g(k).map(|v| match v {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        })
        .unwrap_or_else(|| "—".into())
    };
    let at = |v: &str, t: &str| match g(v).and_then(Value::as_f64) {
        Some(_) => format!("{} at t = {}", num(g(v), 4, "m"), num(g(t), 2, "s")),
        None => "none".into(),
    };
    vec![
        ("scenario".into(), text("scenario")),
        ("method".into(), text("method")),
        ("seed".into(), text("seed")),
        ("robots".into(), text("robots")),
        ("simulated".into(), format!("{} s", text("duration"))),
        (
            "min pair distance".into(),
            at("min_pair_distance", "min_pair_distance_time"),
        ),
        (
            "min obstacle clearance".into(),
            at("min_obstacle_clearance", "min_obstacle_clearance_time"),
        ),
        (
            "outcome".into(),
            phaseswarm_runs::policy::outcome_words(
                g("success_time").and_then(Value::as_f64),
                g("stall_time").and_then(Value::as_f64),
            ),
        ),
        (
            "arrive and stay, failure mode".into(),
            match (run.summary.arrived_and_stayed, run.summary.failure_mode) {
                (Some(a), Some(m)) => format!("{}, {m}", if a { "yes" } else { "no" }),
                _ => "—".into(),
            },
        ),
        (
            "final centre distance".into(),
            num(g("final_center_distance"), 3, "m"),
        ),
        (
            "relaxed QPs".into(),
            format!(
                "{} (max relaxation {})",
                text("qp_relaxed_count"),
                num(g("max_relaxation"), 4, "")
            ),
        ),
        ("termination".into(), text("termination")),
        ("phaseswarm version".into(), run.summary.version.clone()),
    ]
}

fn html_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// `template` with every occurrence of each marker replaced by its value (values are not
/// searched for markers).
fn fill(template: &str, subs: &[(&str, &str)]) -> String {
    let mut out =
        String::with_capacity(template.len() + subs.iter().map(|s| s.1.len()).sum::<usize>());
    let mut rest = template;
    loop {
        let next = subs
            .iter()
            .filter_map(|(m, v)| rest.find(m).map(|i| (i, *m, *v)))
            .min_by_key(|x| x.0);
        match next {
            Some((i, m, v)) => {
                out.push_str(&rest[..i]);
                out.push_str(v);
                rest = &rest[i + m.len()..];
            }
            None => {
                out.push_str(rest);
                return out;
            }
        }
    }
}

/// Write the viewer page of `run_dir` to `out` (its directory must exist). Used by `phaseswarm
/// view` and `phaseswarm reproduce`.
pub fn write_viewer(run_dir: &Path, out: &Path) -> Result<ViewerReport> {
    write_viewer_with(run_dir, out, MAX_SAMPLES)
}

/// [`write_viewer`] with at most `max_samples` robot samples embedded.
pub fn write_viewer_with(run_dir: &Path, out: &Path, max_samples: usize) -> Result<ViewerReport> {
    let run = RunDir::open(run_dir)?;
    if out.file_name().is_none() {
        return Err(bad(format!("--out {}: no file name", out.display())));
    }
    phaseswarm_runs::outdir::check_output_file(out)?;
    let sc = &run.scenario;
    let n = sc.robots.len();
    let series = run.read_series()?;
    let expected = run.expected_frames().max(series.len());
    let p = plan(expected, n, sc.leader, max_samples);
    let frames = run.read_frames(&FrameSelection {
        stride: p.stride,
        robots: p.robots.clone(),
    })?;
    let recorded = series.len();
    let ids: Vec<usize> = p.robots.clone().unwrap_or_else(|| (0..n).collect());
    let m = ids.len();
    let thin = thin_series(&series, MAX_SERIES_ROWS);
    let dt = sc.params.control_period * sc.output_every as f64;

    let mut notes = Vec::new();
    if p.stride > 1 {
        notes.push(format!(
            "one recorded frame in {} ({} of {recorded}, {:.3} s apart instead of {:.3} s)",
            p.stride,
            frames.len(),
            dt * p.stride as f64,
            dt
        ));
    }
    if m < n {
        notes.push(format!(
            "{m} of the {n} robots (evenly spread over the robot numbers, the leader included; neighbour links drawn among these only)"
        ));
    }
    if thin.len() < series.len() {
        notes.push(format!(
            "{} of {} series rows (minimum distances as minima over each bucket)",
            thin.len(),
            series.len()
        ));
    }
    let downsampling = if notes.is_empty() {
        Value::Null
    } else {
        json!({
            "frame_stride": p.stride,
            "frames_recorded": recorded,
            "frames_shown": frames.len(),
            "robots_total": n,
            "robots_shown": m,
            "message": format!(
                "This run is large, so the page is down-sampled to stay under {} MB: it shows {}. The summary and the time series were computed from the full run.",
                MAX_PAGE_BYTES / 1_000_000,
                notes.join("; ")
            ),
        })
    };

    let all = || frames.iter().flat_map(|f| f.robots.iter());
    let qp = |q: QpTag| match q {
        QpTag::None => 0u8,
        QpTag::Solved => 1,
        QpTag::Relaxed => 2,
        QpTag::Failed => 3,
    };
    let (lo, hi) = phase_scale(&frames);
    let leader = frames.first().map_or(0, |f| f.leader);
    let title = run.title();
    let data = json!({
        "format": 1,
        "title": title,
        "subtitle": format!(
            "{n} robots · method {} · seed {} · {} s simulated, recorded every {} s · phaseswarm {}",
            run.summary.method, run.summary.seed, sc.duration, dt, run.summary.version
        ),
        "summary_rows": summary_rows(&run),
        "params": {
            "r_s": sc.params.safety_distance,
            "r_v": sc.params.visible_range,
            "r_c": sc.params.standard_distance,
            "tc": sc.params.control_period,
            "heading_min_speed": sc.params.heading_min_speed,
        },
        "scene": {
            "field": [point(sc.field.0), point(sc.field.1)],
            "obstacles": sc.obstacles.iter().map(obstacle).collect::<Vec<_>>(),
            "waypoints": sc.waypoints.iter().map(|w| point(*w)).collect::<Vec<_>>(),
            "target": point(sc.target),
            "target_radius": sc.target_radius,
        },
        "phase_scale": [lo, hi],
        "frames": {
            "count": frames.len(),
            "robots": m,
            "ids": ids,
            "leader": leader,
            "t": b64_f64(frames.iter().map(|f| f.t)),
            "x": b64_f32(all().map(|r| r.position.x)),
            "y": b64_f32(all().map(|r| r.position.y)),
            "vx": b64_f32(all().map(|r| r.velocity.x)),
            "vy": b64_f32(all().map(|r| r.velocity.y)),
            "phase": b64_f32(all().map(|r| r.phase)),
            "ux": b64_f32(all().map(|r| r.input.x)),
            "uy": b64_f32(all().map(|r| r.input.y)),
            "qp": base64(&all().map(|r| qp(r.qp)).collect::<Vec<u8>>()),
        },
        "series": {
            "t": b64_f64(thin.iter().map(|r| r.t)),
            "min_pair_distance": b64_f32(thin.iter().map(|r| r.min_pair_distance)),
            "min_obstacle_clearance": b64_f32(thin.iter().map(|r| r.min_obstacle_clearance)),
            "center_distance": b64_f32(thin.iter().map(|r| r.center_distance)),
            "mean_speed": b64_f32(thin.iter().map(|r| r.mean_speed)),
        },
        "downsampling": downsampling,
    });
    // `<` only occurs inside JSON strings, where `\u003c` means the same: the text can then
    // never close the <script> element it sits in.
    let data = serde_json::to_string(&data)
        .context("cannot encode the viewer's data")?
        .replace('<', "\\u003c");
    let html = fill(
        TEMPLATE,
        &[
            ("@PHASESWARM_TITLE@", &html_escape(&title)),
            ("@PHASESWARM_VERSION@", env!("CARGO_PKG_VERSION")),
            ("/*@PHASESWARM_CSS@*/", CSS),
            ("/*@PHASESWARM_JS@*/", SCRIPT),
            ("@PHASESWARM_DATA@", &data),
        ],
    );
    if html.len() > MAX_PAGE_BYTES {
        return Err(bad(format!(
            "the viewer page of {} would be {:.1} MB, more than {} MB",
            run_dir.display(),
            html.len() as f64 / 1e6,
            MAX_PAGE_BYTES / 1_000_000
        )));
    }
    phaseswarm_runs::atomic::write_atomic(out, html.as_bytes())?;
    Ok(ViewerReport {
        path: out.to_path_buf(),
        bytes: html.len(),
        frames: (recorded, frames.len()),
        robots: (n, m),
        downsampled: !notes.is_empty(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_standard() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn plans_stay_within_the_budget() {
        assert_eq!(
            plan(1001, 20, 0, MAX_SAMPLES),
            Plan {
                stride: 1,
                robots: None
            }
        );
        for (frames, n, budget) in [
            (100_001, 20, 400_000),
            (1001, 20, 5_000),
            (10_001, 2000, 400_000),
            (1001, 5000, 400_000),
            (50, 100_000, 1000),
        ] {
            let p = plan(frames, n, 7, budget);
            let kept =
                (0..frames).step_by(p.stride).count() + usize::from((frames - 1) % p.stride != 0);
            let robots = p.robots.as_ref().map_or(n, Vec::len);
            assert!(kept * robots <= budget, "{frames} {n} {budget}: {p:?}");
            if let Some(r) = &p.robots {
                assert!(r.contains(&7) && r.windows(2).all(|w| w[0] < w[1]));
                assert!(kept >= frames.min(MIN_FRAMES) / 2);
            }
        }
        // Frames are thinned before robots are dropped.
        assert!(plan(100_001, 20, 0, 400_000).robots.is_none());
    }

    #[test]
    fn markers_are_filled_once_and_values_left_alone() {
        let t = "a @X@ b /*@Y@*/ c @X@";
        assert_eq!(
            fill(t, &[("@X@", "@X@1"), ("/*@Y@*/", "y")]),
            "a @X@1 b y c @X@1"
        );
        // The script must not be able to end the page's <script> element early.
        assert!(!SCRIPT.contains("</script"));
        assert!(!CSS.contains("</style"));
        for m in [
            "@PHASESWARM_DATA@",
            "/*@PHASESWARM_JS@*/",
            "/*@PHASESWARM_CSS@*/",
        ] {
            assert!(TEMPLATE.contains(m), "{m}");
        }
    }

    #[test]
    fn series_are_thinned_keeping_minima() {
        let rows: Vec<SeriesRow> = (0..1000)
            .map(|k| SeriesRow {
                t: k as f64,
                min_pair_distance: if k == 503 { 0.1 } else { 1.0 },
                min_obstacle_clearance: f64::NAN,
                center_distance: 5.0,
                mean_speed: 0.1,
                followers_ahead: 0,
            })
            .collect();
        let thin = thin_series(&rows, 100);
        assert!(thin.len() <= 101);
        assert_eq!(thin.last().unwrap().t, 999.0);
        let min = thin
            .iter()
            .map(|r| r.min_pair_distance)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(min, 0.1);
        assert_eq!(thin_series(&rows[..50], 100).len(), 50);
    }
}
