//! Figures over many runs of one setting (jittered seeds): a time series as median, band and
//! every run faint; and a per-run value as a strip plot per method with a reference line.

use crate::font::FONT_FAMILY;
use crate::lines::{CURVE, LINE_SIZE, REF_RED, Swatch, draw_legend, finite_runs};
use crate::output::{DrawResult, Figure, tick_formatter};
use phaseswarm_core::SeriesRow;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Median and quartiles of the values at each recorded time, over the runs that have a finite
/// value there. Rows of all runs share their times (one recording interval); the result is as
/// long as the longest run.
pub(crate) fn quantile_bands(runs: &[&[SeriesRow]], value: fn(&SeriesRow) -> f64) -> Vec<Band> {
    let len = runs.iter().map(|r| r.len()).max().unwrap_or(0);
    let mut out = Vec::with_capacity(len);
    let mut vals = Vec::with_capacity(runs.len());
    for k in 0..len {
        vals.clear();
        let mut t = f64::NAN;
        for r in runs {
            if let Some(row) = r.get(k) {
                t = row.t;
                let v = value(row);
                if v.is_finite() {
                    vals.push(v);
                }
            }
        }
        if vals.is_empty() || !t.is_finite() {
            continue;
        }
        vals.sort_by(f64::total_cmp);
        out.push(Band {
            t,
            q1: quantile(&vals, 0.25),
            median: quantile(&vals, 0.5),
            q3: quantile(&vals, 0.75),
        });
    }
    out
}

/// Quantile of sorted values, linear between order statistics (type 7, as NumPy).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// One time of [`quantile_bands`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Band {
    pub t: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
}

/// Each run of [`SeedLinesFigure`]: grey, so that it is not mistaken for the band.
const RUN_GREY: RGBColor = RGBColor(150, 150, 150);
/// The middle-50 % band (pale blue, drawn over the runs, which show through it).
const BAND: RGBColor = RGBColor(170, 205, 232);
/// The median (dark blue).
const MEDIAN: RGBColor = RGBColor(8, 69, 148);

/// Fig. 9 over seeds: per panel every run in grey, the 25–75 % band and the median.
pub(crate) struct SeedLinesFigure<'a> {
    pub panels: &'a [(&'a str, &'a [&'a [SeriesRow]])],
    pub value: fn(&SeriesRow) -> f64,
    pub y_desc: &'static str,
    pub reference: (f64, String),
}

impl Figure for SeedLinesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        LINE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (_, h) = root.dim_in_pixel();
        let (plots, legend) = root.split_vertically(h - 44);
        let (mut t0, mut t1, mut top) = (f64::INFINITY, f64::NEG_INFINITY, self.reference.0);
        for (_, runs) in self.panels {
            for r in runs.iter().flat_map(|r| r.iter()) {
                if r.t.is_finite() {
                    t0 = t0.min(r.t);
                    t1 = t1.max(r.t);
                }
                let v = (self.value)(r);
                if v.is_finite() {
                    top = top.max(v);
                }
            }
        }
        if !(t0.is_finite() && t1 > t0) {
            (t0, t1) = (0.0, 1.0);
        }
        let top = if top > 0.0 { top * 1.1 } else { 1.0 };
        let (x_fmt, y_fmt) = (tick_formatter(t0, t1, 8), tick_formatter(0.0, top, 8));
        let cells = plots.split_evenly((1, self.panels.len().max(1)));
        let mut n_runs = 0;
        for (cell, (title, runs)) in cells.iter().zip(self.panels) {
            n_runs = n_runs.max(runs.len());
            let mut chart = ChartBuilder::on(cell)
                .caption(*title, (FONT_FAMILY, 22))
                .margin(10)
                .margin_right(24)
                .x_label_area_size(48)
                .y_label_area_size(72)
                .build_cartesian_2d(t0..t1, 0.0..top)?;
            chart
                .configure_mesh()
                .x_desc(crate::TIME_LABEL)
                .y_desc(self.y_desc)
                .axis_desc_style((FONT_FAMILY, 17))
                .label_style((FONT_FAMILY, 14))
                .x_labels(8)
                .y_labels(8)
                .bold_line_style(RGBColor(225, 225, 225))
                .light_line_style(TRANSPARENT)
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .draw()?;
            chart.draw_series(std::iter::once(DashedPathElement::new(
                vec![(t0, self.reference.0), (t1, self.reference.0)],
                9,
                6,
                REF_RED.stroke_width(2),
            )))?;
            for run in runs.iter() {
                for seg in finite_runs(run, self.value) {
                    chart.draw_series(LineSeries::new(seg, RUN_GREY.stroke_width(1)))?;
                }
            }
            let bands = quantile_bands(runs, self.value);
            if !bands.is_empty() {
                let mut poly: Vec<(f64, f64)> = bands.iter().map(|b| (b.t, b.q3)).collect();
                poly.extend(bands.iter().rev().map(|b| (b.t, b.q1)));
                chart.draw_series(std::iter::once(Polygon::new(poly, BAND.mix(0.75).filled())))?;
                // A thin line through at most ~300 points: a thick polyline of thousands of
                // short segments draws jagged.
                let step = bands.len().div_ceil(300).max(1);
                let last = bands.len() - 1;
                chart.draw_series(LineSeries::new(
                    bands
                        .iter()
                        .enumerate()
                        .filter(|(k, _)| k % step == 0 || *k == last)
                        .map(|(_, b)| (b.t, b.median)),
                    MEDIAN.stroke_width(2),
                ))?;
            }
        }
        let entries = vec![
            (format!("median over {n_runs} runs"), MEDIAN, Swatch::Line),
            ("middle 50 % of runs".to_string(), BAND, Swatch::Band),
            ("each run".to_string(), RUN_GREY, Swatch::Thin),
            (self.reference.1.clone(), REF_RED, Swatch::Dashed),
        ];
        draw_legend(&legend, &entries)
    }
}

/// A per-run value as a strip plot per group (one dot per run, spread sideways), with the
/// median as a black bar and a dashed reference line.
pub(crate) struct StripFigure<'a> {
    pub title: &'a str,
    pub subtitle: &'a str,
    pub y_desc: &'a str,
    pub groups: &'a [(&'a str, &'a [f64])],
    pub reference: (f64, String),
}

/// A deterministic spread in [−1, 1] for dot `i` (golden-ratio sequence).
fn spread(i: usize) -> f64 {
    let u = (i as f64 * 0.618_033_988_749_895).fract();
    2.0 * u - 1.0
}

impl Figure for StripFigure<'_> {
    fn size(&self) -> (u32, u32) {
        // Two panels: the values, and their distance from the reference on a log scale.
        (
            2 * (260 + 220 * self.groups.len() as u32).clamp(700, 1400),
            620,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (w, _) = root.dim_in_pixel();
        let centre = Pos::new(HPos::Center, VPos::Center);
        root.draw_text(
            self.title,
            &TextStyle::from((FONT_FAMILY, 24).into_font()).pos(centre),
            (w as i32 / 2, 22),
        )?;
        root.draw_text(
            self.subtitle,
            &TextStyle::from((FONT_FAMILY, 16).into_font())
                .color(&RGBColor(80, 80, 80))
                .pos(centre),
            (w as i32 / 2, 50),
        )?;
        let body = root.margin(70, 0, 0, 0);
        let (bw, _) = body.dim_in_pixel();
        let (body, right) = body.split_horizontally(bw / 2);
        let vals = self
            .groups
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .filter(|v| v.is_finite());
        let (mut lo, mut hi) = (self.reference.0, self.reference.0);
        for v in vals {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let pad = 0.08 * (hi - lo).max(1e-3);
        let (lo, hi) = (lo - pad, hi + pad);
        let n = self.groups.len();
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, lo..hi)?;
        let y_fmt = tick_formatter(lo, hi, 8);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(2))
            .x_label_formatter(&|_| String::new())
            .y_labels(8)
            .y_label_formatter(&y_fmt)
            .y_desc(self.y_desc)
            .axis_desc_style((FONT_FAMILY, 17))
            .label_style((FONT_FAMILY, 15))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        chart.draw_series(std::iter::once(DashedPathElement::new(
            vec![(-0.5, self.reference.0), (n as f64 - 0.5, self.reference.0)],
            9,
            6,
            REF_RED.stroke_width(2),
        )))?;
        // The label at the left end, clear of the dots that sit on the line.
        let (rx, ry) = chart.backend_coord(&(-0.5, self.reference.0));
        root.draw_text(
            &self.reference.1,
            &TextStyle::from((FONT_FAMILY, 15).into_font())
                .color(&REF_RED)
                .pos(Pos::new(HPos::Left, VPos::Bottom)),
            (rx + 6, ry - 4),
        )?;
        let label = TextStyle::from((FONT_FAMILY, 16).into_font()).pos(centre);
        for (i, (name, v)) in self.groups.iter().enumerate() {
            let x = i as f64;
            chart.draw_series(v.iter().enumerate().filter(|(_, y)| y.is_finite()).map(
                |(k, &y)| Circle::new((x + 0.22 * spread(k), y), 5, CURVE.mix(0.65).filled()),
            ))?;
            let mut s: Vec<f64> = v.iter().copied().filter(|y| y.is_finite()).collect();
            if !s.is_empty() {
                s.sort_by(f64::total_cmp);
                let med = quantile(&s, 0.5);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x - 0.3, med), (x + 0.3, med)],
                    BLACK.stroke_width(2),
                )))?;
            }
            let (px, py) = chart.backend_coord(&(x, lo));
            root.draw_text(&format!("{name} ({} runs)", v.len()), &label, (px, py + 18))?;
        }
        self.draw_gap_panel(root, &right)
    }
}

/// The floor of the log panel: a value within this of the reference is drawn on the floor.
const GAP_FLOOR: f64 = 1e-16;

impl StripFigure<'_> {
    /// The right panel: |value − reference| per run on a log scale, red below the reference,
    /// blue at or above it, with the 1e-6 tolerance dashed — the micrometre dips a linear axis
    /// cannot show.
    fn draw_gap_panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let r = self.reference.0;
        let n = self.groups.len();
        let top = self
            .groups
            .iter()
            .flat_map(|(_, v)| v.iter())
            .filter(|v| v.is_finite())
            .map(|v| (v - r).abs())
            .fold(1e-5f64, f64::max)
            * 3.0;
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, (GAP_FLOOR..top).log_scale())?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(2))
            .x_label_formatter(&|_| String::new())
            .y_labels(8)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .y_desc("|distance − reference| (m, log scale)")
            .axis_desc_style((FONT_FAMILY, 17))
            .label_style((FONT_FAMILY, 15))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        chart.draw_series(std::iter::once(DashedPathElement::new(
            vec![(-0.5, 1e-6), (n as f64 - 0.5, 1e-6)],
            9,
            6,
            REF_RED.stroke_width(2),
        )))?;
        let (rx, ry) = chart.backend_coord(&(-0.5, 1e-6));
        root.draw_text(
            "tolerance 1e-6 m: red dots above it are violations",
            &TextStyle::from((FONT_FAMILY, 15).into_font())
                .color(&REF_RED)
                .pos(Pos::new(HPos::Left, VPos::Bottom)),
            (rx + 6, ry - 4),
        )?;
        let label = TextStyle::from((FONT_FAMILY, 16).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (i, (name, v)) in self.groups.iter().enumerate() {
            let x = i as f64;
            for (k, &y) in v.iter().enumerate().filter(|(_, y)| y.is_finite()) {
                let gap = (y - r).abs().max(GAP_FLOOR);
                let p = (x + 0.22 * spread(k), gap);
                if y < r {
                    chart.draw_series(std::iter::once(Circle::new(
                        p,
                        5,
                        REF_RED.mix(0.75).filled(),
                    )))?;
                } else {
                    chart.draw_series(std::iter::once(Circle::new(p, 5, CURVE.stroke_width(2))))?;
                }
            }
            let (px, py) = chart.backend_coord(&(x, GAP_FLOOR));
            root.draw_text(name, &label, (px, py + 18))?;
        }
        let (w, _) = area.dim_in_pixel();
        area.draw_text(
            "filled red: below the reference by; open blue: above it by (at the floor: within 1e-16 m)",
            &TextStyle::from((FONT_FAMILY, 14).into_font())
                .color(&RGBColor(80, 80, 80))
                .pos(Pos::new(HPos::Center, VPos::Top)),
            (w as i32 / 2, 0),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, d: f64) -> SeriesRow {
        SeriesRow {
            t,
            min_pair_distance: 0.0,
            min_obstacle_clearance: 0.0,
            center_distance: d,
            mean_speed: 0.0,
            followers_ahead: 0,
        }
    }

    #[test]
    fn bands_are_quartiles_per_time() {
        let a = [row(0.0, 1.0), row(1.0, 4.0)];
        let b = [row(0.0, 2.0), row(1.0, f64::NAN)];
        let c = [row(0.0, 3.0)];
        let bands = quantile_bands(&[&a, &b, &c], |r| r.center_distance);
        assert_eq!(bands.len(), 2);
        assert_eq!((bands[0].q1, bands[0].median, bands[0].q3), (1.5, 2.0, 2.5));
        // Only one finite value at t = 1.
        assert_eq!((bands[1].t, bands[1].median, bands[1].q1), (1.0, 4.0, 4.0));
    }
}
