//! Snapshot grids of the swarm in the field (Figs. 7 and 8), robots coloured by phase.

use crate::colormap::Scale;
use crate::font::FONT_FAMILY;
use crate::output::{DrawResult, Figure, tick_formatter};
use phaseswarm_core::{Frame, Obstacle, QpTag, Scenario, Vec2};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;

/// Size of the snapshot figures (pixels).
pub(crate) const SNAPSHOT_SIZE: (u32, u32) = (1500, 1000);
/// Grid of panels (rows, columns).
pub(crate) const GRID: (usize, usize) = (2, 3);
/// Label of the colour bar.
pub(crate) const PHASE_LABEL: &str = "φ_i − φ_leader (rad)";

const OBSTACLE_FILL: RGBColor = RGBColor(160, 160, 160);
const OBSTACLE_EDGE: RGBColor = RGBColor(90, 90, 90);
const FIELD_FILL: RGBColor = RGBColor(250, 250, 250);
const PATH: RGBColor = RGBColor(60, 60, 60);
const TARGET: RGBColor = RGBColor(217, 95, 2);
const TARGET_FILL: RGBAColor = RGBAColor(217, 95, 2, 0.10);
const LEADER_RING: RGBColor = RGBColor(230, 0, 0);
const COLORBAR_WIDTH: u32 = 150;

/// The snapshot grid of one run.
pub(crate) struct SnapshotFigure<'a> {
    pub scenario: &'a Scenario,
    pub frames: &'a [&'a Frame],
    pub title: &'a str,
    pub scale: Scale,
    /// The run's success time and stall time, to mark the panels at or after them.
    pub success_time: Option<f64>,
    pub stall_time: Option<f64>,
}

/// Fill of the leader's disc: neutral, not a colormap colour (its relative phase is 0 by
/// definition, so a colour would say nothing).
const LEADER_FILL: RGBColor = RGBColor(255, 255, 255);

/// Phase of every robot relative to the leader of its frame, over all frames.
pub(crate) fn relative_phases<'a>(frames: &'a [&'a Frame]) -> impl Iterator<Item = f64> + 'a {
    frames.iter().flat_map(|f| {
        let lead = f.robots[f.leader].phase;
        f.robots.iter().map(move |r| r.phase - lead)
    })
}

/// Ranges holding `[x0, x1] × [y0, y1]`, centred on it and widened along one axis so that one
/// metre is the same number of pixels in x and in y on a `pw × ph` plotting area.
pub(crate) fn equal_aspect(
    x: (f64, f64),
    y: (f64, f64),
    pw: u32,
    ph: u32,
) -> (Range<f64>, Range<f64>) {
    let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let s = ((x.1 - x.0) / pw).max((y.1 - y.0) / ph);
    let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
    let (hx, hy) = (0.5 * s * pw, 0.5 * s * ph);
    (cx - hx..cx + hx, cy - hy..cy + hy)
}

/// The same points with the first repeated at the end, for outlines.
fn closed(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if let Some(&p) = pts.first() {
        pts.push(p);
    }
    pts
}

impl SnapshotFigure<'_> {
    /// `t = 40.0 s`, with the run's state at that time when it is past an event:
    /// `· stalled since 27.0 s` or `· target reached at 64.9 s`.
    pub(crate) fn panel_title(&self, t: f64) -> String {
        let eps = 1e-9;
        let mut s = format!("t = {t:.1} s");
        match (self.success_time, self.stall_time) {
            (Some(ts), _) if t + eps >= ts => {
                s.push_str(&format!(" · target reached at {ts:.1} s"))
            }
            (_, Some(st)) if t + eps >= st && self.success_time.is_none_or(|ts| t < ts) => {
                s.push_str(&format!(" · stalled since {st:.1} s"))
            }
            _ => {}
        }
        s
    }

    fn any_relaxed(&self) -> bool {
        self.frames
            .iter()
            .any(|f| f.robots.iter().any(|r| r.qp == QpTag::Relaxed))
    }

    /// One panel: axes at equal aspect ratio, then the scene and the robots of `frame`.
    fn draw_panel<DB: DrawingBackend>(
        &self,
        cell: &DrawingArea<DB, Shift>,
        frame: &Frame,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sc = self.scenario;
        let area = cell.titled(&self.panel_title(frame.t), (FONT_FAMILY, 20))?;
        let mut builder = ChartBuilder::on(&area);
        builder
            .margin(6)
            .margin_right(16)
            .x_label_area_size(44)
            .y_label_area_size(52);
        // A first chart only to learn the plotting area's size (building draws nothing).
        let (pw, ph) = builder
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)?
            .plotting_area()
            .dim_in_pixel();
        let (lo, hi) = sc.field;
        let pad = 0.02 * (hi.x - lo.x).max(hi.y - lo.y);
        let (xr, yr) = equal_aspect((lo.x - pad, hi.x + pad), (lo.y - pad, hi.y + pad), pw, ph);
        let (x_fmt, y_fmt) = (
            tick_formatter(xr.start, xr.end, 6),
            tick_formatter(yr.start, yr.end, 6),
        );
        // Pixels per metre (the same in x and y); circles are drawn as true circles of this size.
        let px_per_m = f64::from(pw) / (xr.end - xr.start);
        let px = |r: f64| (r * px_per_m).round().max(1.0) as i32;
        let mut chart = builder.build_cartesian_2d(xr, yr)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .axis_desc_style((FONT_FAMILY, 16))
            .label_style((FONT_FAMILY, 13))
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .draw()?;

        draw_scene(&mut chart, sc, &px)?;
        self.draw_robots(&mut chart, frame, &px)?;
        Ok(())
    }

    /// Robots as discs of radius r_s/2 coloured by phase relative to the leader, the leader
    /// ringed, and a white dot on every robot whose QP was relaxed.
    fn draw_robots<DB: DrawingBackend>(
        &self,
        chart: &mut PanelChart<'_, DB>,
        frame: &Frame,
        px: &dyn Fn(f64) -> i32,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sc = self.scenario;
        let r = 0.5 * sc.params.safety_distance;
        let lead_phase = frame.robots[frame.leader].phase;
        let disc = px(r);
        let at = |p: Vec2| (p.x, p.y);
        chart.draw_series(frame.robots.iter().map(|s| {
            Circle::new(
                at(s.position),
                disc,
                self.scale.color(s.phase - lead_phase).filled(),
            )
        }))?;
        chart.draw_series(
            frame
                .robots
                .iter()
                .map(|s| Circle::new(at(s.position), disc, BLACK.stroke_width(1))),
        )?;
        let leader = frame.robots[frame.leader].position;
        chart.draw_series(std::iter::once(Circle::new(
            at(leader),
            disc,
            LEADER_FILL.filled(),
        )))?;
        chart.draw_series(std::iter::once(Circle::new(
            at(leader),
            disc,
            BLACK.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(Circle::new(
            at(leader),
            px(r * 1.35).max(disc + 3),
            LEADER_RING.stroke_width(3),
        )))?;
        // Robots whose QP had to be relaxed: a small white dot ringed in black at the centre.
        let relaxed = || {
            frame
                .robots
                .iter()
                .filter(|s| s.qp == QpTag::Relaxed)
                .map(|s| (s.position.x, s.position.y))
        };
        chart.draw_series(relaxed().map(|p| Circle::new(p, 3, WHITE.filled())))?;
        chart.draw_series(relaxed().map(|p| Circle::new(p, 3, BLACK.stroke_width(1))))?;
        Ok(())
    }

    fn draw_colorbar<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        const LABEL_ROOM: u32 = 38;
        let Scale { lo, hi } = self.scale;
        let mut chart = ChartBuilder::on(area)
            .margin_top(60)
            .margin_bottom(90)
            .margin_left(20)
            .margin_right(LABEL_ROOM)
            .set_label_area_size(LabelAreaPosition::Right, 56)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        const STEPS: usize = 128;
        chart.draw_series((0..STEPS).map(|k| {
            let a = lo + (hi - lo) * k as f64 / STEPS as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / STEPS as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                self.scale.color(0.5 * (a + b)).filled(),
            )
        }))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            BLACK,
        )))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style((FONT_FAMILY, 14))
            .y_labels(10)
            .y_label_formatter(&tick_formatter(lo, hi, 10))
            .draw()?;
        // The scale label, reading upwards, centred on the bar.
        let (w, _) = area.dim_in_pixel();
        let (_, ys) = chart.plotting_area().get_pixel_range();
        let (_, y0) = area.get_base_pixel();
        let style = TextStyle::from((FONT_FAMILY, 18).into_font())
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Center));
        area.draw_text(
            PHASE_LABEL,
            &style,
            ((w - LABEL_ROOM / 2) as i32, (ys.start + ys.end) / 2 - y0),
        )?;
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let style =
            TextStyle::from((FONT_FAMILY, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        let robot = format!(
            "robot, coloured by phase (disc radius r_s/2 = {} m)",
            0.5 * self.scenario.params.safety_distance
        );
        let target = format!("target area (radius {} m)", self.scenario.target_radius);
        let mut entries: Vec<&str> = vec![&robot, "leader", "leader's path", &target, "obstacle"];
        if self.any_relaxed() {
            entries.push("QP relaxed");
        }
        const SAMPLE: i32 = 34;
        const GAP: i32 = 8;
        const SPACING: i32 = 40;
        let widths: Vec<i32> = entries
            .iter()
            .map(|e| area.estimate_text_size(e, &style).map(|(w, _)| w as i32))
            .collect::<Result<_, _>>()?;
        let total: i32 = widths.iter().map(|w| SAMPLE + GAP + w).sum::<i32>()
            + SPACING * (entries.len() as i32 - 1);
        let (w, h) = area.dim_in_pixel();
        let y = h as i32 / 2;
        let mut x = (w as i32 - total) / 2;
        for (k, (label, tw)) in entries.iter().zip(&widths).enumerate() {
            let c = (x + SAMPLE / 2, y);
            match k {
                0 => {
                    // Three discs across the colour scale: robots are coloured by phase.
                    for (dx, f) in [(-11, 0.0), (0, 0.5), (11, 1.0)] {
                        let v = self.scale.lo + f * (self.scale.hi - self.scale.lo);
                        let p = (c.0 + dx, c.1);
                        area.draw(&Circle::new(p, 6, self.scale.color(v).filled()))?;
                        area.draw(&Circle::new(p, 6, BLACK.stroke_width(1)))?;
                    }
                }
                1 => {
                    area.draw(&Circle::new(c, 9, LEADER_FILL.filled()))?;
                    area.draw(&Circle::new(c, 9, BLACK.stroke_width(1)))?;
                    area.draw(&Circle::new(c, 12, LEADER_RING.stroke_width(3)))?;
                }
                2 => area.draw(&DashedPathElement::new(
                    vec![(x, y), (x + SAMPLE, y)],
                    7,
                    5,
                    PATH.stroke_width(2),
                ))?,
                3 => area.draw(&Circle::new(c, 11, TARGET.stroke_width(2)))?,
                4 => area.draw(&Rectangle::new(
                    [(x + 4, y - 10), (x + SAMPLE - 4, y + 10)],
                    OBSTACLE_FILL.filled(),
                ))?,
                _ => {
                    area.draw(&Circle::new(c, 9, self.scale.color(self.scale.lo).filled()))?;
                    area.draw(&Circle::new(c, 3, WHITE.filled()))?;
                    area.draw(&Circle::new(c, 3, BLACK.stroke_width(1)))?;
                }
            }
            area.draw_text(label, &style, (x + SAMPLE + GAP, y))?;
            x += SAMPLE + GAP + tw + SPACING;
        }
        Ok(())
    }
}

impl Figure for SnapshotFigure<'_> {
    fn size(&self) -> (u32, u32) {
        SNAPSHOT_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.margin(6, 4, 4, 4);
        let body = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(self.title, (FONT_FAMILY, 28))?
        };
        let (legend, body) = body.split_vertically(40);
        self.draw_legend(&legend)?;
        let (w, _) = body.dim_in_pixel();
        let (grid, bar) = body.split_horizontally(w - COLORBAR_WIDTH);
        for (cell, frame) in grid.split_evenly(GRID).iter().zip(self.frames) {
            self.draw_panel(cell, frame)?;
        }
        self.draw_colorbar(&bar)
    }
}

/// A panel's chart: metres in x and y.
type PanelChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The field, the target area, the leader's planned path and the obstacles of one panel; `px`
/// turns metres into pixels.
fn draw_scene<DB: DrawingBackend>(
    chart: &mut PanelChart<'_, DB>,
    sc: &Scenario,
    px: &dyn Fn(f64) -> i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = sc.field;
    // Field.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(lo.x, lo.y), (hi.x, hi.y)],
        FIELD_FILL.filled(),
    )))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(lo.x, lo.y), (hi.x, hi.y)],
        RGBColor(200, 200, 200),
    )))?;

    // Target area and the leader's path.
    let target = (sc.target.x, sc.target.y);
    chart.draw_series(std::iter::once(Circle::new(
        target,
        px(sc.target_radius),
        TARGET_FILL.filled(),
    )))?;
    chart.draw_series(std::iter::once(Circle::new(
        target,
        px(sc.target_radius),
        TARGET.stroke_width(2),
    )))?;
    let path: Vec<(f64, f64)> = sc.waypoints.iter().map(|w| (w.x, w.y)).collect();
    chart.draw_series(std::iter::once(DashedPathElement::new(
        path,
        7,
        5,
        PATH.stroke_width(2),
    )))?;

    // Obstacles.
    for o in &sc.obstacles {
        match o {
            Obstacle::Rect { min, max } => {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(min.x, min.y), (max.x, max.y)],
                    OBSTACLE_FILL.filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(min.x, min.y), (max.x, max.y)],
                    OBSTACLE_EDGE,
                )))?;
            }
            Obstacle::Polygon { vertices } => {
                let pts: Vec<(f64, f64)> = vertices.iter().map(|v| (v.x, v.y)).collect();
                chart.draw_series(std::iter::once(Polygon::new(
                    pts.clone(),
                    OBSTACLE_FILL.filled(),
                )))?;
                chart.draw_series(std::iter::once(PathElement::new(
                    closed(pts),
                    OBSTACLE_EDGE,
                )))?;
            }
            Obstacle::Circle { center, radius } => {
                let c = (center.x, center.y);
                chart.draw_series(std::iter::once(Circle::new(
                    c,
                    px(*radius),
                    OBSTACLE_FILL.filled(),
                )))?;
                chart.draw_series(std::iter::once(Circle::new(c, px(*radius), OBSTACLE_EDGE)))?;
            }
            Obstacle::Segment { a, b } => {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(a.x, a.y), (b.x, b.y)],
                    OBSTACLE_EDGE.stroke_width(3),
                )))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_aspect_widens_one_axis() {
        let (x, y) = equal_aspect((0.0, 16.0), (0.0, 16.0), 400, 300);
        assert!((x.end - x.start) / 400.0 - (y.end - y.start) / 300.0 < 1e-12);
        assert!((y.start, y.end) == (0.0, 16.0));
        assert!((x.start + 16.0 / 6.0).abs() < 1e-12 && (x.end - 16.0 - 16.0 / 6.0).abs() < 1e-12);
        let (x, y) = equal_aspect((0.0, 10.0), (0.0, 2.0), 100, 100);
        assert_eq!((x.start, x.end), (0.0, 10.0));
        assert_eq!((y.start, y.end), (-4.0, 6.0));
    }
}
