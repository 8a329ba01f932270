//! Tests of the animation module.

use super::*;
use phaseswarm_core::RobotSample;

fn recording(relaxed_at: Option<usize>) -> (Scenario, Vec<Frame>) {
    let sc = phaseswarm_core::scenario::narrow_passage();
    let frames = (0..=50)
        .map(|k| {
            let t = k as f64 * 0.2;
            Frame {
                step: k * 10,
                t,
                leader: sc.leader,
                robots: sc
                    .robots
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| RobotSample {
                        position: Vec2::new(p.x + 0.1 * t, p.y),
                        velocity: Vec2::new(0.1, 0.0),
                        phase: 0.4 * t + 0.01 * i as f64 * t,
                        input: Vec2::new(0.0, 0.0),
                        qp: if Some(k) == relaxed_at && i == 3 {
                            QpTag::Relaxed
                        } else {
                            QpTag::Solved
                        },
                    })
                    .collect(),
            }
        })
        .collect();
    (sc, frames)
}

#[test]
fn frame_times_cover_the_recording() {
    assert_eq!(frame_times(0.0, 2.0, 1.0, 1.0), vec![0.0, 1.0, 2.0]);
    assert_eq!(frame_times(0.0, 2.5, 1.0, 1.0), vec![0.0, 1.0, 2.0, 2.5]);
    assert_eq!(frame_times(0.0, 0.0, 15.0, 10.0), vec![0.0]);
    let t = frame_times(0.0, 200.0, 15.0, 10.0);
    assert_eq!(t.len(), 301);
    assert!((t[300] - 200.0).abs() < 1e-9);
    assert!(frame_times(1.0, 0.0, 1.0, 1.0).is_empty());
    assert!(frame_times(0.0, 1.0, 0.0, 1.0).is_empty());
}

#[test]
fn ticks_are_round() {
    let (t, d) = nice_ticks(0.0, 16.0, 8);
    assert_eq!(t, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0]);
    assert_eq!(d, 0);
    let (t, d) = nice_ticks(-0.48, 0.1, 6);
    assert_eq!(d, 1);
    assert_eq!(t.len(), 6);
    assert!((t[0] + 0.4).abs() < 1e-12);
}

#[test]
fn palette_is_full_and_never_picks_transparent() {
    let mut q = Quantizer::new();
    assert_eq!(q.colors.len(), 256);
    for c in [WHITE, BLACK, [255, 0, 255], [1, 2, 3], TARGET] {
        assert_ne!(q.index(c), 0);
    }
    let w = q.index(WHITE);
    assert_eq!(q.colors[usize::from(w)], WHITE);
    let r = q.index(LEADER_RING);
    assert_eq!(q.colors[usize::from(r)], LEADER_RING);
    // Every viridis colour maps to a close palette colour.
    for k in 0..=100 {
        let c = rgb(viridis(k as f64 / 100.0));
        let i = q.index(c);
        let p = q.colors[usize::from(i)];
        let err: i32 = (0..3)
            .map(|i| (i32::from(c[i]) - i32::from(p[i])).abs())
            .max()
            .unwrap();
        assert!(err <= 6, "viridis({k}%) = {c:?} maps to {p:?}");
    }
}

#[test]
fn options_are_checked() {
    let ok = AnimationOptions::default();
    assert!(ok.check().is_ok());
    for bad in [
        AnimationOptions {
            fps: 0.0,
            ..ok.clone()
        },
        AnimationOptions {
            fps: f64::NAN,
            ..ok.clone()
        },
        AnimationOptions {
            speed: -1.0,
            ..ok.clone()
        },
        AnimationOptions {
            size: (10, 10),
            ..ok.clone()
        },
    ] {
        assert!(bad.check().is_err(), "{bad:?}");
    }
}

#[test]
fn gif_decodes_with_the_expected_frames_and_no_leftovers() {
    let dir = tempfile::tempdir().unwrap();
    let (sc, frames) = recording(Some(20));
    let path = dir.path().join("a.gif");
    let opts = AnimationOptions {
        size: (320, 240),
        fps: 10.0,
        speed: 2.0,
        title: "test".into(),
        phase_range: None,
    };
    let info = write_gif(&path, &sc, &frames, &opts).unwrap();
    assert_eq!(info.frames, 51);
    let mut opt = gif::DecodeOptions::new();
    opt.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opt.read_info(File::open(&path).unwrap()).unwrap();
    assert_eq!((dec.width(), dec.height()), (320, 240));
    let mut n = 0;
    while dec.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    assert_eq!(n, 51);
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "only the GIF is left");
    // Bad input: a message, and nothing written.
    let bad = AnimationOptions { fps: 55.0, ..opts };
    assert!(write_gif(&dir.path().join("b.gif"), &sc, &frames, &bad).is_err());
    assert!(
        write_gif(
            &dir.path().join("c.gif"),
            &sc,
            &[],
            &AnimationOptions::default()
        )
        .is_err()
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn png_still_shows_the_leader_ring_and_the_relaxed_marker() {
    let dir = tempfile::tempdir().unwrap();
    let (sc, frames) = recording(Some(10));
    let path = dir.path().join("f.png");
    let opts = AnimationOptions::default();
    write_png_frame(&path, &sc, &frames, 2.0, &opts).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), DEFAULT_SIZE);
    let lay = Layout::new(&sc, DEFAULT_SIZE);
    let has_near = |p: Vec2, c: Rgb, reach: f64| {
        let (cx, cy) = lay.px(p);
        let r = reach as i64;
        (-r..=r).any(|dy| {
            (-r..=r).any(|dx| {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                img.get_pixel(x as u32, y as u32).0 == c
            })
        })
    };
    let f = &frames[10];
    let disc = 0.5 * sc.params.safety_distance * lay.s;
    assert!(has_near(
        f.robots[f.leader].position,
        LEADER_RING,
        disc * 1.6
    ));
    assert!(has_near(f.robots[3].position, WHITE, 2.0));
    assert!(!has_near(f.robots[4].position, WHITE, 2.0));
}

#[test]
fn rgb_frames_have_the_picture_size() {
    let (sc, frames) = recording(None);
    let opts = AnimationOptions {
        size: (240, 180),
        fps: 5.0,
        speed: 5.0,
        title: String::new(),
        phase_range: None,
    };
    let mut n = 0;
    let info = render_rgb_frames(Path::new("x.mp4"), &sc, &frames, &opts, |b| {
        assert_eq!(b.len(), 240 * 180 * 3);
        n += 1;
        Ok(())
    })
    .unwrap();
    assert_eq!((info.frames, n), (11, 11));
}

#[test]
fn an_rgb_frame_in_memory_is_the_png_still() {
    let dir = tempfile::tempdir().unwrap();
    let (sc, frames) = recording(Some(10));
    let opts = AnimationOptions::default();
    let path = dir.path().join("f.png");
    write_png_frame(&path, &sc, &frames, 2.0, &opts).unwrap();
    let png = image::open(&path).unwrap().to_rgb8().into_raw();
    let px = render_rgb_frame(&sc, &frames, 2.0, &opts).unwrap();
    assert_eq!(px.len(), (DEFAULT_SIZE.0 * DEFAULT_SIZE.1 * 3) as usize);
    assert!(px == png, "the same picture as the PNG still");
    assert!(render_rgb_frame(&sc, &frames, f64::NAN, &opts).is_err());
    assert!(render_rgb_frame(&sc, &[], 0.0, &opts).is_err());
}

/// A given phase range replaces the recording's own: phases below it take the low end's colour,
/// above it the high end's; a range that is not finite lo < hi is refused.
#[test]
fn a_given_phase_range_sets_the_colours() {
    let (sc, frames) = recording(None);
    let lay = Layout::new(&sc, DEFAULT_SIZE);
    let f = &frames[10];
    // A follower's phase relative to the leader at t = 2 s, and the pixel at its centre.
    let follower = (0..f.robots.len()).find(|&i| i != f.leader).unwrap();
    let rel = f.robots[follower].phase - f.robots[f.leader].phase;
    let centre = |opts: &AnimationOptions| {
        let px = render_rgb_frame(&sc, &frames, 2.0, opts).unwrap();
        let (x, y) = lay.px(f.robots[follower].position);
        let k = 3 * (y as usize * DEFAULT_SIZE.0 as usize + x as usize);
        [px[k], px[k + 1], px[k + 2]]
    };
    let with = |lo: f64, hi: f64| AnimationOptions {
        phase_range: Some((lo, hi)),
        ..Default::default()
    };
    let low = rgb(viridis(0.0));
    let high = rgb(viridis(1.0));
    assert_eq!(centre(&with(rel + 1.0, rel + 2.0)), low);
    assert_eq!(centre(&with(rel - 2.0, rel - 1.0)), high);
    let own = centre(&AnimationOptions::default());
    assert_ne!(
        own, low,
        "the recording's own range does not put it at an end"
    );
    for (lo, hi) in [
        (1.0, 1.0),
        (2.0, 1.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
    ] {
        assert!(with(lo, hi).check().is_err(), "({lo}, {hi})");
        assert!(render_rgb_frame(&sc, &frames, 2.0, &with(lo, hi)).is_err());
    }
}
