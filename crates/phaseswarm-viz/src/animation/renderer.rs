//! The frame renderer: the static picture once, then each animation frame on top of it.

use super::*;

/// Draws animation frames of one recording.
pub(super) struct Renderer<'a> {
    pub(super) frames: &'a [Frame],
    pub(super) lay: Layout,
    pub(super) scale: Scale,
    pub(super) text: Text,
    /// Robot disc radius (px).
    pub(super) disc: f64,
    /// Half of one animation frame's slot of simulated time (relaxed-QP markers).
    pub(super) half_slot: f64,
    pub(super) speed: f64,
    /// The static picture.
    pub(super) background: Canvas,
    /// The static picture plus the leader's trail up to recorded frame `trail_upto − 1`.
    pub(super) base: Canvas,
    pub(super) trail_upto: usize,
    pub(super) trail_last: (f64, f64),
    pub(super) out: Canvas,
}

pub(super) fn check_input(path: &Path, sc: &Scenario, frames: &[Frame]) -> Result<(), VizError> {
    let err = |reason: String| VizError::Input {
        path: path.to_path_buf(),
        reason,
    };
    let Some(first) = frames.first() else {
        return Err(err("the recording has no frames".into()));
    };
    let n = first.robots.len();
    if n == 0 {
        return Err(err("the recording has no robots".into()));
    }
    let mut prev = f64::NEG_INFINITY;
    for f in frames {
        if f.robots.len() != n {
            return Err(err(format!(
                "the frame at t = {} s has {} robots, the first frame {n}",
                f.t,
                f.robots.len()
            )));
        }
        if f.leader >= n {
            return Err(err(format!(
                "the frame at t = {} s has leader index {} but {n} robots",
                f.t, f.leader
            )));
        }
        if !(f.t.is_finite() && f.t >= prev) {
            return Err(err(format!(
                "frame times must be finite and in order; t = {} s follows t = {prev} s",
                f.t
            )));
        }
        prev = f.t;
    }
    let (lo, hi) = sc.field;
    if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
        return Err(err(
            "the scenario's field needs min < max in both coordinates".into(),
        ));
    }
    let r = sc.params.safety_distance;
    if !(r.is_finite() && r > 0.0) {
        return Err(err(format!("r_s must be a finite number > 0, got {r}")));
    }
    Ok(())
}

impl<'a> Renderer<'a> {
    pub(super) fn new(
        path: &Path,
        sc: &Scenario,
        frames: &'a [Frame],
        opts: &AnimationOptions,
    ) -> Result<Renderer<'a>, VizError> {
        opts.check().map_err(|reason| VizError::Input {
            path: path.to_path_buf(),
            reason,
        })?;
        check_input(path, sc, frames)?;
        let text = Text::new().ok_or_else(|| VizError::Draw {
            path: path.to_path_buf(),
            message: "the embedded DejaVu Sans font could not be loaded".into(),
        })?;
        let lay = Layout::new(sc, opts.size);
        let scale = match opts.phase_range {
            Some((lo, hi)) => Scale { lo, hi },
            None => Scale::covering(frames.iter().flat_map(|f| {
                let lead = f.robots[f.leader].phase;
                f.robots.iter().map(move |r| r.phase - lead)
            })),
        };
        let disc = 0.5 * sc.params.safety_distance * lay.s;
        let mut r = Renderer {
            frames,
            scale,
            text,
            disc,
            half_slot: 0.5 * opts.speed / opts.fps,
            speed: opts.speed,
            background: Canvas::new(lay.w, lay.h, WHITE),
            base: Canvas::new(1, 1, WHITE),
            trail_upto: 0,
            trail_last: (0.0, 0.0),
            out: Canvas::new(lay.w, lay.h, WHITE),
            lay,
        };
        r.draw_background(sc, &opts.title);
        r.base = r.background.clone();
        Ok(r)
    }

    /// The static picture: the scene, the metre ticks, the colour bar, the title and the legend.
    pub(super) fn draw_background(&mut self, sc: &Scenario, title: &str) {
        let (lay, text, cv) = (&self.lay, &self.text, &mut self.background);
        draw_scene(cv, lay, sc);
        draw_field_ticks(cv, lay, text, sc.field);
        draw_colour_bar(cv, lay, text, &self.scale);
        let last_t = self.frames.last().map_or(0.0, |f| f.t);
        draw_title(cv, lay, text, title, &time_label(last_t, self.speed));
        draw_legend(cv, lay, text, sc.target_radius);
    }

    /// Index `k` of the last recorded frame at or before `t` (0 before the first), and the weight
    /// of frame `k + 1` for the interpolation.
    pub(super) fn locate(&self, t: f64) -> (usize, f64) {
        let n = self.frames.len();
        let after = self.frames.partition_point(|f| f.t <= t);
        if after == 0 {
            return (0, 0.0);
        }
        let k = after - 1;
        if k + 1 >= n {
            return (n - 1, 0.0);
        }
        let (a, b) = (self.frames[k].t, self.frames[k + 1].t);
        let w = if b > a {
            ((t - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (k, w)
    }

    pub(super) fn extend_trail(&mut self, upto: usize) {
        if upto + 1 < self.trail_upto {
            self.base = self.background.clone();
            self.trail_upto = 0;
        }
        let w = 1.8 * self.lay.u;
        for j in self.trail_upto..=upto {
            let f = &self.frames[j];
            let p = self.lay.px(f.robots[f.leader].position);
            if j == 0 {
                self.trail_last = p;
            } else if (p.0 - self.trail_last.0).hypot(p.1 - self.trail_last.1) >= 2.0 {
                self.base.segment(self.trail_last, p, w, TRAIL);
                self.trail_last = p;
            }
        }
        self.trail_upto = self.trail_upto.max(upto + 1);
    }

    /// Draw the animation frame at simulated time `t`; `slot`: mark QP relaxations of recorded
    /// frames within `t ± half_slot` (otherwise only those of the nearest recorded frame).
    pub(super) fn render(&mut self, t: f64, slot: bool) -> &Canvas {
        let (k, w) = self.locate(t);
        self.extend_trail(k);
        self.out.px.copy_from_slice(&self.base.px);
        let frames = self.frames;
        let f0 = &frames[k];
        let f1 = &frames[(k + 1).min(frames.len() - 1)];
        let lerp = |a: f64, b: f64| a + w * (b - a);
        let pos = |i: usize| {
            let (a, b) = (f0.robots[i].position, f1.robots[i].position);
            Vec2::new(lerp(a.x, b.x), lerp(a.y, b.y))
        };
        let lead = f0.leader;
        let lead_phase = lerp(f0.robots[lead].phase, f1.robots[lead].phase);

        // The trail's last piece, to the leader's current position.
        let lp = self.lay.px(pos(lead));
        self.out
            .segment(self.trail_last, lp, 1.8 * self.lay.u, TRAIL);

        // Which robots had a relaxed QP in this frame's slot.
        let n = f0.robots.len();
        let mut relaxed = vec![false; n];
        let (lo, hi) = if slot {
            (
                frames.partition_point(|f| f.t <= t - self.half_slot),
                frames.partition_point(|f| f.t <= t + self.half_slot),
            )
        } else {
            let near = if w > 0.5 { k + 1 } else { k }.min(frames.len() - 1);
            (near, near + 1)
        };
        for f in &frames[lo..hi.max(lo)] {
            for (i, r) in f.robots.iter().enumerate() {
                relaxed[i] |= r.qp == QpTag::Relaxed;
            }
        }

        let u = self.lay.u;
        let ow = (1.0 * u).max(1.0);
        for i in 0..n {
            let (x, y) = self.lay.px(pos(i));
            let phase = lerp(f0.robots[i].phase, f1.robots[i].phase) - lead_phase;
            // The leader white (ringed red below), as in Figs. 7 and 8.
            let c = if i == lead {
                WHITE
            } else {
                rgb(self.scale.color(phase))
            };
            self.out.disc(x, y, self.disc, c, BLACK, ow);
        }
        self.out.ring(
            lp.0,
            lp.1,
            (self.disc * 1.35).max(self.disc + 3.0),
            2.5 * u,
            LEADER_RING,
            1.0,
        );
        let dot = (0.25 * self.disc).min(4.0 * u).max(2.0);
        for (i, &r) in relaxed.iter().enumerate() {
            if r {
                let (x, y) = self.lay.px(pos(i));
                self.out.disc(x, y, dot, WHITE, BLACK, 1.0);
            }
        }

        // A still has no speed-up to show.
        let label = if slot {
            time_label(t, self.speed)
        } else {
            format!("t = {t:.1} s")
        };
        self.text.draw(
            &mut self.out,
            &label,
            14.0 * u,
            (self.lay.w as f64 - 10.0 * u, 18.0 * u),
            1.0,
            TEXT,
        );
        &self.out
    }
}

/// The field, the target area, the planned path and the obstacles (filled).
fn draw_scene(cv: &mut Canvas, lay: &Layout, sc: &Scenario) {
    let u = lay.u;
    let (lo, hi) = sc.field;
    let (ax, ay) = lay.px(Vec2::new(lo.x, hi.y));
    let (bx, by) = lay.px(Vec2::new(hi.x, lo.y));
    cv.fill_rect(ax, ay, bx, by, FIELD_FILL, 1.0);
    for (p, q) in [
        ((ax, ay), (bx, ay)),
        ((bx, ay), (bx, by)),
        ((bx, by), (ax, by)),
        ((ax, by), (ax, ay)),
    ] {
        cv.segment(p, q, 1.0, FIELD_EDGE);
    }

    // Target area and the planned path.
    let (tx, ty) = lay.px(sc.target);
    let tr = sc.target_radius * lay.s;
    cv.soft_disc(tx, ty, tr, TARGET, TARGET_FILL_ALPHA);
    cv.ring(tx, ty, tr, 2.0 * u, TARGET, 1.0);
    let path: Vec<(f64, f64)> = sc.waypoints.iter().map(|&p| lay.px(p)).collect();
    cv.polyline(&path, 1.6 * u, PATH, Some((7.0 * u, 5.0 * u)));

    // Obstacles, filled.
    for o in &sc.obstacles {
        match o {
            Obstacle::Rect { min, max } => {
                let pts = [
                    Vec2::new(min.x, min.y),
                    Vec2::new(max.x, min.y),
                    Vec2::new(max.x, max.y),
                    Vec2::new(min.x, max.y),
                ]
                .map(|p| lay.px(p));
                cv.polygon(&pts, OBSTACLE_FILL);
                let mut ring = pts.to_vec();
                ring.push(pts[0]);
                cv.polyline(&ring, 1.0, OBSTACLE_EDGE, None);
            }
            Obstacle::Polygon { vertices } => {
                let pts: Vec<(f64, f64)> = vertices.iter().map(|&p| lay.px(p)).collect();
                cv.polygon(&pts, OBSTACLE_FILL);
                let mut ring = pts.clone();
                ring.push(pts[0]);
                cv.polyline(&ring, 1.0, OBSTACLE_EDGE, None);
            }
            Obstacle::Circle { center, radius } => {
                let (cx, cy) = lay.px(*center);
                cv.disc(cx, cy, radius * lay.s, OBSTACLE_FILL, OBSTACLE_EDGE, 1.0);
            }
            Obstacle::Segment { a, b } => {
                cv.segment(lay.px(*a), lay.px(*b), (3.0 * u).max(2.0), OBSTACLE_EDGE);
            }
        }
    }
}

/// Metre ticks below and left of the field, and the axis labels.
fn draw_field_ticks(cv: &mut Canvas, lay: &Layout, text: &Text, (lo, hi): (Vec2, Vec2)) {
    let u = lay.u;
    let tick = 12.5 * u;
    let (xt, xd) = nice_ticks(lo.x, hi.x, 8);
    for v in xt {
        let (x, _) = lay.px(Vec2::new(v, lo.y));
        cv.segment((x, lay.fy1), (x, lay.fy1 + 4.0 * u), 1.0, TEXT);
        let label = format_tick(v, xd);
        text.draw(cv, &label, tick, (x, lay.fy1 + 12.0 * u), 0.5, TEXT);
    }
    let (yt, yd) = nice_ticks(lo.y, hi.y, 8);
    for v in yt {
        let (_, y) = lay.px(Vec2::new(lo.x, v));
        cv.segment((lay.fx0 - 4.0 * u, y), (lay.fx0, y), 1.0, TEXT);
        let label = format_tick(v, yd);
        text.draw(cv, &label, tick, (lay.fx0 - 6.0 * u, y), 1.0, TEXT);
    }
    let cx = 0.5 * (lay.fx0 + lay.fx1);
    text.draw(cv, "x (m)", 13.0 * u, (cx, lay.fy1 + 28.0 * u), 0.5, TEXT);
    text.draw_up(
        cv,
        "y (m)",
        13.0 * u,
        lay.fx0 - 38.0 * u,
        0.5 * (lay.fy0 + lay.fy1),
        TEXT,
    );
}

/// The colour bar of the relative phase, with its ticks and label.
fn draw_colour_bar(cv: &mut Canvas, lay: &Layout, text: &Text, scale: &Scale) {
    let u = lay.u;
    let tick = 12.5 * u;
    let (bx0, by0, bx1, by1) = lay.bar;
    let (lo_v, hi_v) = (scale.lo, scale.hi);
    let rows = (by1 - by0).ceil() as i64;
    for k in 0..rows {
        let y = by0 + k as f64;
        let f = 1.0 - (k as f64 + 0.5) / (by1 - by0);
        let c = rgb(viridis(f));
        cv.fill_rect(bx0, y, bx1, (y + 1.0).min(by1), c, 1.0);
    }
    // The outline on the pixels just outside the bar.
    let (ox0, oy0, ox1, oy1) = (bx0 - 0.5, by0 - 0.5, bx1 + 0.5, by1 + 0.5);
    for (p, q) in [
        ((ox0, oy0), (ox1, oy0)),
        ((ox1, oy0), (ox1, oy1)),
        ((ox1, oy1), (ox0, oy1)),
        ((ox0, oy1), (ox0, oy0)),
    ] {
        cv.segment(p, q, 1.0, BLACK);
    }
    let (ticks, dec) = nice_ticks(lo_v, hi_v, 6);
    let mut label_w: f64 = 0.0;
    for v in ticks {
        let y = by1 - (v - lo_v) / (hi_v - lo_v) * (by1 - by0);
        cv.segment((bx1, y), (bx1 + 4.0 * u, y), 1.0, BLACK);
        let label = format_tick(v, dec);
        label_w = label_w.max(text.width(&label, tick));
        text.draw(cv, &label, tick, (bx1 + 6.0 * u, y), 0.0, TEXT);
    }
    text.draw_up(
        cv,
        crate::snapshot::PHASE_LABEL,
        11.0 * u,
        bx1 + 6.0 * u + label_w + 12.0 * u,
        0.5 * (by0 + by1),
        TEXT,
    );
}

/// The title, in the room the time label leaves (smaller, or left out, if need be).
fn draw_title(cv: &mut Canvas, lay: &Layout, text: &Text, title: &str, time_label: &str) {
    let u = lay.u;
    let time_w = text.width(time_label, 14.0 * u);
    let room = lay.w as f64 - time_w - 30.0 * u;
    let mut size = 14.0 * u;
    while size > 7.0 && text.width(title, size) > room {
        size -= 0.5;
    }
    if !title.is_empty() && text.width(title, size) <= room {
        text.draw(cv, title, size, (10.0 * u, 18.0 * u), 0.0, TEXT);
    }
}

/// The legend along the bottom (left out when there is no room).
fn draw_legend(cv: &mut Canvas, lay: &Layout, text: &Text, target_radius: f64) {
    let u = lay.u;
    let y = lay.h as f64 - 14.0 * u;
    let labels = [
        "leader".to_string(),
        "planned path".into(),
        "leader's trail".into(),
        format!("target (radius {} m)", target_radius),
        "obstacle".into(),
        "QP relaxed".into(),
    ];
    let sample = 22.0 * u;
    let (gap, spacing) = (5.0 * u, 16.0 * u);
    let mut size = 11.0 * u;
    let total = |size: f64| {
        labels
            .iter()
            .map(|l| sample + gap + text.width(l, size))
            .sum::<f64>()
            + spacing * (labels.len() - 1) as f64
    };
    while total(size) > lay.w as f64 - 8.0 && size > 7.0 {
        size -= 0.5;
    }
    if total(size) > lay.w as f64 {
        return; // No room for a legend.
    }
    let mut x = 0.5 * (lay.w as f64 - total(size));
    let r = 6.0 * u;
    let mid = viridis(0.5);
    for (k, l) in labels.iter().enumerate() {
        let c = (x + sample / 2.0, y);
        match k {
            0 => {
                cv.disc(c.0, c.1, r, WHITE, BLACK, 1.0);
                cv.ring(c.0, c.1, r * 1.35, 2.0 * u, LEADER_RING, 1.0);
            }
            1 => cv.polyline(
                &[(x, y), (x + sample, y)],
                1.6 * u,
                PATH,
                Some((5.0 * u, 3.0 * u)),
            ),
            2 => cv.segment((x, y), (x + sample, y), 1.8 * u, TRAIL),
            3 => cv.ring(c.0, c.1, r * 1.2, 2.0 * u, TARGET, 1.0),
            4 => cv.fill_rect(
                x + 3.0 * u,
                y - 6.0 * u,
                x + sample - 3.0 * u,
                y + 6.0 * u,
                OBSTACLE_FILL,
                1.0,
            ),
            _ => {
                cv.disc(c.0, c.1, r, rgb(mid), BLACK, 1.0);
                cv.disc(c.0, c.1, 2.5 * u, WHITE, BLACK, 1.0);
            }
        }
        text.draw(cv, l, size, (x + sample + gap, y), 0.0, TEXT);
        x += sample + gap + text.width(l, size) + spacing;
    }
}

pub(super) fn time_label(t: f64, speed: f64) -> String {
    format!("t = {t:.1} s   ({}× real time)", fmt_speed(speed))
}

pub(super) fn fmt_speed(s: f64) -> String {
    if (s - s.round()).abs() < 1e-9 {
        format!("{}", s.round())
    } else {
        format!("{s}")
    }
}
