//! The convergence plot of a parameter search ([`convergence_figure`]): each evaluation's
//! objective as a point and the best so far as a step line, one colour per optimizer, with
//! horizontal reference lines (e.g. the untuned parameters).

use crate::font::FONT_FAMILY;
use crate::output::{self, DrawResult, Figure, tick_formatter};
use crate::{VizError, input_error};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// One optimizer's evaluations, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceSeries {
    /// Legend label.
    pub label: String,
    /// The objective of evaluation 1, 2, …
    pub values: Vec<f64>,
    /// The best objective after evaluation 1, 2, … (same length as `values`).
    pub best: Vec<f64>,
}

/// A convergence plot.
#[derive(Debug, Clone, Copy)]
pub struct ConvergenceChart<'a> {
    /// Title.
    pub title: &'a str,
    /// A line under the title.
    pub subtitle: &'a str,
    /// Description of the x axis (evaluations).
    pub x_desc: &'a str,
    /// Description of the objective (y axis).
    pub y_desc: &'a str,
    /// One series per optimizer.
    pub series: &'a [ConvergenceSeries],
    /// Horizontal reference lines: label and value (drawn dashed).
    pub refs: &'a [(String, f64)],
}

const PALETTE: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
const REF: RGBColor = RGBColor(214, 39, 40);

/// Draw the chart into `stem.png` and `stem.svg`; returns both paths, PNG first.
pub fn convergence_figure(
    stem: &Path,
    chart: &ConvergenceChart<'_>,
) -> Result<Vec<PathBuf>, VizError> {
    if chart.series.is_empty() || chart.series.iter().all(|s| s.values.is_empty()) {
        return Err(input_error(stem, "no evaluations given"));
    }
    for s in chart.series {
        if s.best.len() != s.values.len() {
            return Err(input_error(
                stem,
                format!(
                    "series {:?}: {} best-so-far values for {} evaluations",
                    s.label,
                    s.best.len(),
                    s.values.len()
                ),
            ));
        }
        if s.values.iter().chain(&s.best).any(|v| !v.is_finite()) {
            return Err(input_error(
                stem,
                format!("series {:?} holds a value that is not finite", s.label),
            ));
        }
    }
    if chart.refs.iter().any(|(_, v)| !v.is_finite()) {
        return Err(input_error(stem, "a reference value is not finite"));
    }
    output::write_figure(stem, &ConvergenceFigure { chart: *chart })
}

struct ConvergenceFigure<'a> {
    chart: ConvergenceChart<'a>,
}

impl Figure for ConvergenceFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 640)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let c = &self.chart;
        let (w, _) = root.dim_in_pixel();
        let centre = Pos::new(HPos::Center, VPos::Center);
        root.draw_text(
            c.title,
            &TextStyle::from((FONT_FAMILY, 24).into_font()).pos(centre),
            (w as i32 / 2, 22),
        )?;
        root.draw_text(
            c.subtitle,
            &TextStyle::from((FONT_FAMILY, 15).into_font())
                .color(&RGBColor(80, 80, 80))
                .pos(centre),
            (w as i32 / 2, 50),
        )?;
        let n = c.series.iter().map(|s| s.values.len()).max().unwrap_or(1);
        let (lo, hi) = value_range(c);
        let pad = 0.06 * (hi - lo);
        let (y0, y1) = (lo - pad, hi + pad);
        let (x0, x1) = (0.5, n as f64 + 0.5);
        let body = root.margin(70, 48, 0, 0);
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        // Evaluations are counted: whole-number ticks only (a small budget gives few of them).
        let n_ticks = n.min(10);
        let xf = |v: &f64| {
            if (v - v.round()).abs() < 1e-9 && *v >= 1.0 {
                format!("{}", v.round() as i64)
            } else {
                String::new()
            }
        };
        let yf = tick_formatter(y0, y1, 8);
        chart
            .configure_mesh()
            .x_desc(c.x_desc)
            .y_desc(c.y_desc)
            .axis_desc_style((FONT_FAMILY, 17))
            .label_style((FONT_FAMILY, 14))
            .x_labels(n_ticks + 1)
            .y_labels(8)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        for (_, v) in c.refs {
            let mut x = x0;
            let dash = (x1 - x0) / 80.0;
            while x < x1 {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, *v), ((x + dash * 0.6).min(x1), *v)],
                    REF.stroke_width(2),
                )))?;
                x += dash;
            }
        }
        for (j, s) in c.series.iter().enumerate() {
            let color = PALETTE[j % PALETTE.len()];
            chart.draw_series(
                s.values
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| Circle::new((i as f64 + 1.0, v), 3, color.mix(0.5).filled())),
            )?;
            let mut step = Vec::new();
            for (i, &b) in s.best.iter().enumerate() {
                let x = i as f64 + 1.0;
                if let Some(&(_, prev)) = step.last() {
                    step.push((x, prev));
                }
                step.push((x, b));
            }
            chart.draw_series(std::iter::once(PathElement::new(
                step,
                color.stroke_width(3),
            )))?;
        }
        draw_legend(root, c)
    }
}

/// The smallest and largest value over every series, best-so-far curve and reference line
/// (widened to 1 when they are all equal).
fn value_range(c: &ConvergenceChart<'_>) -> (f64, f64) {
    let all = c
        .series
        .iter()
        .flat_map(|s| s.values.iter().chain(&s.best))
        .chain(c.refs.iter().map(|(_, v)| v));
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in all {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi - lo < 1e-9 {
        lo -= 0.5;
        hi += 0.5;
    }
    (lo, hi)
}

/// The legend below the plot: one entry per series, then the reference lines.
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &ConvergenceChart<'_>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style =
        TextStyle::from((FONT_FAMILY, 16).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let mut entries: Vec<(String, RGBColor, bool)> = c
        .series
        .iter()
        .enumerate()
        .map(|(j, s)| (s.label.clone(), PALETTE[j % PALETTE.len()], false))
        .collect();
    entries.extend(c.refs.iter().map(|(l, _)| (l.clone(), REF, true)));
    let (_, h) = root.dim_in_pixel();
    let y = h as i32 - 24;
    let mut x = 90;
    for (label, color, dashed) in entries {
        // The reference lines are dashed in the plot, and so in the legend.
        if dashed {
            for k in 0..3 {
                root.draw(&PathElement::new(
                    vec![(x + 12 * k, y), (x + 12 * k + 7, y)],
                    color.stroke_width(2),
                ))?;
            }
        } else {
            root.draw(&PathElement::new(
                vec![(x, y), (x + 32, y)],
                color.stroke_width(3),
            ))?;
        }
        root.draw_text(&label, &style, (x + 40, y))?;
        let (tw, _) = root.estimate_text_size(&label, &style)?;
        x += 40 + tw as i32 + 36;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_series_are_errors_and_good_ones_are_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("c");
        let s = ConvergenceSeries {
            label: "a".into(),
            values: vec![0.1, 0.3, 0.2],
            best: vec![0.1, 0.3, 0.3],
        };
        let chart = |series: &[ConvergenceSeries]| {
            convergence_figure(
                &stem,
                &ConvergenceChart {
                    title: "t",
                    subtitle: "s",
                    x_desc: "x",
                    y_desc: "y",
                    series,
                    refs: &[("base".into(), 0.25)],
                },
            )
        };
        let paths = chart(std::slice::from_ref(&s)).unwrap();
        assert!(paths.iter().all(|p| p.exists()));
        let mut bad = s.clone();
        bad.best.pop();
        assert!(chart(&[bad]).is_err());
        let mut nan = s;
        nan.values[0] = f64::NAN;
        assert!(chart(&[nan]).is_err());
    }
}
