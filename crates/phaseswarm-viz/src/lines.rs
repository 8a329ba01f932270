//! Line figures over time, one panel per run: Fig. 6 (minimum pair distance) and Fig. 9
//! (distance from the swarm centre to the target).

use crate::font::FONT_FAMILY;
use crate::output::{DrawResult, Figure, tick_formatter};
use phaseswarm_core::SeriesRow;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Size of the line figures (pixels).
pub(crate) const LINE_SIZE: (u32, u32) = (1200, 500);

/// Most tick labels per axis.
const X_LABELS: usize = 8;
const Y_LABELS: usize = 8;

/// Measured curve colour (blue).
pub(crate) const CURVE: RGBColor = RGBColor(31, 119, 180);
/// First reference line colour (red).
pub(crate) const REF_RED: RGBColor = RGBColor(214, 39, 40);
/// Second reference line colour (green).
pub(crate) const REF_GREEN: RGBColor = RGBColor(44, 160, 44);

/// A horizontal reference line.
pub(crate) struct RefLine {
    pub value: f64,
    pub color: RGBColor,
    pub label: String,
}

/// Panels of one quantity over time with horizontal reference lines and a shared legend.
pub(crate) struct LineFigure<'a> {
    pub panels: &'a [(&'a str, &'a [SeriesRow])],
    pub value: fn(&SeriesRow) -> f64,
    pub x_desc: &'static str,
    pub y_desc: &'static str,
    pub curve_label: &'static str,
    pub refs: Vec<RefLine>,
    /// Per panel (same order; missing entries: none), an event time to mark with a dotted
    /// vertical line and a label, e.g. "stalled from 27.0 s".
    pub marks: Vec<Option<crate::PanelMark>>,
}

/// Colour of event marks.
pub(crate) const MARK: RGBColor = RGBColor(90, 90, 90);

/// The finite `(t, value)` points of `rows`, split into runs wherever a value is not finite
/// (so a gap in the data is a gap in the curve, not a straight line across it).
pub(crate) fn finite_runs(
    rows: &[SeriesRow],
    value: fn(&SeriesRow) -> f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for r in rows {
        let v = value(r);
        if v.is_finite() && r.t.is_finite() {
            cur.push((r.t, v));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

impl LineFigure<'_> {
    /// Shared axis ranges over all panels: time span of the data, values from 0 to a little above
    /// the largest value or reference line.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut top = self.refs.iter().map(|r| r.value).fold(0.0f64, f64::max);
        for (_, rows) in self.panels {
            for r in rows.iter().filter(|r| r.t.is_finite()) {
                t0 = t0.min(r.t);
                t1 = t1.max(r.t);
                let v = (self.value)(r);
                if v.is_finite() {
                    top = top.max(v);
                }
            }
        }
        if !(t0.is_finite() && t1.is_finite()) {
            (t0, t1) = (0.0, 1.0);
        } else if t1 <= t0 {
            t1 = t0 + 1.0;
        }
        let top = if top > 0.0 { top * 1.1 } else { 1.0 };
        ((t0, t1), (0.0, top))
    }
}

impl Figure for LineFigure<'_> {
    fn size(&self) -> (u32, u32) {
        LINE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (_, h) = root.dim_in_pixel();
        let (plots, legend) = root.split_vertically(h - 44);
        let ((t0, t1), (y0, y1)) = self.ranges();
        let (x_fmt, y_fmt) = (
            tick_formatter(t0, t1, X_LABELS),
            tick_formatter(y0, y1, Y_LABELS),
        );
        let cells = plots.split_evenly((1, self.panels.len().max(1)));
        for (k, (cell, (title, rows))) in cells.iter().zip(self.panels).enumerate() {
            let mut chart = ChartBuilder::on(cell)
                .caption(*title, (FONT_FAMILY, 22))
                .margin(10)
                .margin_right(24)
                .x_label_area_size(48)
                .y_label_area_size(72)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(self.x_desc)
                .y_desc(self.y_desc)
                .axis_desc_style((FONT_FAMILY, 17))
                .label_style((FONT_FAMILY, 14))
                .x_labels(X_LABELS)
                .y_labels(Y_LABELS)
                .bold_line_style(RGBColor(225, 225, 225))
                .light_line_style(TRANSPARENT)
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .draw()?;
            for run in finite_runs(rows, self.value) {
                chart.draw_series(LineSeries::new(run, CURVE.stroke_width(2)))?;
            }
            // Reference lines dashed and over the curve: a curve running along one (cbf on
            // r_s) shows in the gaps between the dashes, and the line stays visible.
            for r in &self.refs {
                chart.draw_series(std::iter::once(DashedPathElement::new(
                    vec![(t0, r.value), (t1, r.value)],
                    9,
                    6,
                    r.color.stroke_width(2),
                )))?;
            }
            if let Some(Some(m)) = self.marks.get(k) {
                draw_mark(&chart, m, (y0, y1))?;
            }
        }
        let mut entries = vec![(self.curve_label.to_string(), CURVE, false)];
        entries.extend(self.refs.iter().map(|r| (r.label.clone(), r.color, true)));
        draw_line_legend(&legend, &entries)
    }
}

/// A dotted vertical line at the mark's time with its label at the top, left of the line when
/// it is in the right half of the panel.
pub(crate) fn draw_mark<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    m: &crate::PanelMark,
    (y0, y1): (f64, f64),
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (t0, t1) = (chart.x_range().start, chart.x_range().end);
    if !(m.t.is_finite() && m.t >= t0 && m.t <= t1) {
        return Ok(());
    }
    chart.plotting_area().draw(&DashedPathElement::new(
        vec![(m.t, y0), (m.t, y1)],
        3,
        4,
        MARK.stroke_width(2),
    ))?;
    let right_half = m.t > 0.5 * (t0 + t1);
    let (px, py) = chart.backend_coord(&(m.t, y1));
    let style = TextStyle::from((FONT_FAMILY, 16).into_font())
        .color(&MARK)
        .pos(Pos::new(
            if right_half { HPos::Right } else { HPos::Left },
            VPos::Top,
        ));
    let (ax, ay) = chart.plotting_area().get_base_pixel();
    let dx = if right_half { -6 } else { 6 };
    chart.plotting_area().strip_coord_spec().draw_text(
        &m.label,
        &style,
        (px - ax + dx, py - ay + 6),
    )?;
    Ok(())
}

/// One centred row of legend entries: a short line in the entry's colour, then its label.
pub(crate) fn draw_line_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, bool)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let entries: Vec<(String, RGBColor, Swatch)> = entries
        .iter()
        .map(|(l, c, d)| {
            (
                l.clone(),
                *c,
                if *d { Swatch::Dashed } else { Swatch::Line },
            )
        })
        .collect();
    draw_legend(area, &entries)
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Swatch {
    /// A solid line (a measured curve).
    Line,
    /// A thin solid line (one faint run among many).
    Thin,
    /// A dashed line (a reference).
    Dashed,
    /// A filled box (a band).
    Band,
}

/// A one-row legend, centred in `area`, each entry drawn as its [`Swatch`].
pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Swatch)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    const SAMPLE: i32 = 36;
    const GAP: i32 = 8;
    const SPACING: i32 = 36;
    let style =
        TextStyle::from((FONT_FAMILY, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let widths: Vec<i32> = entries
        .iter()
        .map(|(label, _, _)| {
            area.estimate_text_size(label, &style)
                .map(|(w, _)| w as i32)
        })
        .collect::<Result<_, _>>()?;
    let total: i32 =
        widths.iter().map(|w| SAMPLE + GAP + w).sum::<i32>() + SPACING * (entries.len() as i32 - 1);
    let (w, h) = area.dim_in_pixel();
    let y = h as i32 / 2;
    let mut x = (w as i32 - total) / 2;
    for ((label, color, swatch), tw) in entries.iter().zip(&widths) {
        // Measured curves solid, reference lines dashed, bands filled (as drawn).
        match swatch {
            Swatch::Line | Swatch::Thin => area.draw(&PathElement::new(
                vec![(x, y), (x + SAMPLE, y)],
                color.stroke_width(if *swatch == Swatch::Line { 3 } else { 1 }),
            ))?,
            Swatch::Dashed => area.draw(&DashedPathElement::new(
                vec![(x, y), (x + SAMPLE, y)],
                9,
                6,
                color.stroke_width(3),
            ))?,
            Swatch::Band => area.draw(&Rectangle::new(
                [(x, y - 8), (x + SAMPLE, y + 8)],
                color.filled(),
            ))?,
        }
        area.draw_text(label, &style, (x + SAMPLE + GAP, y))?;
        x += SAMPLE + GAP + tw + SPACING;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, d: f64) -> SeriesRow {
        SeriesRow {
            t,
            min_pair_distance: d,
            min_obstacle_clearance: f64::INFINITY,
            center_distance: 0.0,
            mean_speed: 0.0,
            followers_ahead: 0,
        }
    }

    #[test]
    fn non_finite_values_split_the_curve() {
        let rows = [
            row(0.0, 1.0),
            row(1.0, f64::INFINITY),
            row(2.0, 0.5),
            row(3.0, 0.6),
            row(4.0, f64::NAN),
        ];
        let runs = finite_runs(&rows, |r| r.min_pair_distance);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 0.5), (3.0, 0.6)]]);
    }

    #[test]
    fn ranges_are_shared_and_hold_the_reference_lines() {
        let a = [row(0.0, 0.5), row(10.0, 0.7)];
        let b = [row(0.0, 2.0), row(20.0, f64::INFINITY)];
        let panels = [("a", &a[..]), ("b", &b[..])];
        let fig = LineFigure {
            panels: &panels,
            value: |r| r.min_pair_distance,
            x_desc: "",
            y_desc: "",
            curve_label: "",
            refs: vec![RefLine {
                value: 3.0,
                color: REF_RED,
                label: String::new(),
            }],
            marks: Vec::new(),
        };
        let ((t0, t1), (y0, y1)) = fig.ranges();
        assert_eq!((t0, t1, y0), (0.0, 20.0, 0.0));
        assert!((y1 - 3.3).abs() < 1e-12);
    }
}
