//! Plots of sweep results: rates per setting with their 95% interval bars
//! ([`rate_figure`]), and a heat map of a rate over a two-setting grid ([`heatmap_figure`]).
//!
//! Settings are drawn as categories, evenly spaced and labelled with their values (the values a
//! sweep runs are few and often not evenly spaced: c ∈ {0, 0.1, 0.3, 1, 3}). Like every figure of
//! this crate, both are written as `STEM.png` and `STEM.svg`, atomically, with the embedded
//! DejaVu Sans.

use crate::colormap::viridis;
use crate::font::FONT_FAMILY;
use crate::output::{self, DrawResult, Figure};
use crate::{VizError, input_error};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// A rate (a fraction in [0, 1]) with its interval and sample size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rate {
    /// The rate.
    pub rate: f64,
    /// Lower end of its interval.
    pub lo: f64,
    /// Upper end of its interval.
    pub hi: f64,
    /// Runs it is computed from.
    pub n: usize,
    /// Share of those runs that violate the safety distance r_s (0 for a safe method); a point
    /// with a share above 0 is drawn over a hatched bar and labelled
    /// "violates r_s in N % of runs", so a high success rate bought by collisions cannot pass
    /// for a good one.
    pub violates: f64,
}

/// One series of a [`RateChart`]: a rate per category (`None` where there is no data).
#[derive(Debug, Clone, PartialEq)]
pub struct RateSeries {
    /// Legend label (unused when the chart has a single series).
    pub label: String,
    /// One entry per category.
    pub points: Vec<Option<Rate>>,
}

/// A rate against the values of one setting.
#[derive(Debug, Clone, Copy)]
pub struct RateChart<'a> {
    /// Title.
    pub title: &'a str,
    /// A line under the title (what the bars are, how many runs).
    pub subtitle: &'a str,
    /// Description of the setting (x axis).
    pub x_desc: &'a str,
    /// Description of the rate (y axis), e.g. `success rate (%)`.
    pub y_desc: &'a str,
    /// The setting's values, in order; a label may hold line breaks (`\n`).
    pub categories: &'a [String],
    /// Series, each with one point per category.
    pub series: &'a [RateSeries],
    /// Join the points of a series by lines (for ordered settings).
    pub connect: bool,
}

/// A rate over a grid of two settings.
#[derive(Debug, Clone, Copy)]
pub struct HeatMap<'a> {
    /// Title.
    pub title: &'a str,
    /// A line under the title.
    pub subtitle: &'a str,
    /// Description of the first setting (x axis).
    pub x_desc: &'a str,
    /// Description of the second setting (y axis).
    pub y_desc: &'a str,
    /// Values of the first setting.
    pub x_categories: &'a [String],
    /// Values of the second setting.
    pub y_categories: &'a [String],
    /// `cells[j][i]`: the rate at x value `i`, y value `j` (`None`: no data).
    pub cells: &'a [Vec<Option<Rate>>],
    /// Label of the colour bar, e.g. `success rate (%)`.
    pub value_desc: &'a str,
}

/// Series colours (the tab10 palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const GRID: RGBColor = RGBColor(225, 225, 225);
const NO_DATA: RGBColor = RGBColor(235, 235, 235);

fn check_rate(stem: &Path, what: &str, r: &Rate) -> Result<(), VizError> {
    let ok = |v: f64| v.is_finite() && (0.0..=1.0).contains(&v);
    // Interval ends computed in floating point may miss the rate by rounding (k = n gives
    // hi = 0.9999999999999998): a tolerance of 1e-9.
    if ok(r.rate) && ok(r.lo) && ok(r.hi) && r.lo <= r.rate + 1e-9 && r.rate <= r.hi + 1e-9 {
        Ok(())
    } else {
        Err(input_error(
            stem,
            format!(
                "{what}: needs 0 <= lo <= rate <= hi <= 1, got rate {} in [{}, {}]",
                r.rate, r.lo, r.hi
            ),
        ))
    }
}

/// Success (or any) rates against the values of one setting: a point per series and category
/// with its interval as a bar (capped), the value in per cent next to it when there is one
/// series, a legend below when there are several. Series are spread a little sideways within a
/// category so their bars do not hide each other.
///
/// Writes `stem.png` and `stem.svg` (width grows with the categories) and returns both paths,
/// PNG first.
pub fn rate_figure(stem: &Path, chart: &RateChart<'_>) -> Result<Vec<PathBuf>, VizError> {
    if chart.categories.is_empty() {
        return Err(input_error(stem, "no categories given"));
    }
    if chart.series.is_empty() {
        return Err(input_error(stem, "no series given"));
    }
    for s in chart.series {
        if s.points.len() != chart.categories.len() {
            return Err(input_error(
                stem,
                format!(
                    "series {:?} has {} points for {} categories",
                    s.label,
                    s.points.len(),
                    chart.categories.len()
                ),
            ));
        }
        for (p, c) in s.points.iter().zip(chart.categories) {
            if let Some(r) = p {
                check_rate(stem, &format!("series {:?} at {c:?}", s.label), r)?;
            }
        }
    }
    output::write_figure(stem, &RateFigure { chart: *chart })
}

/// A rate over a two-setting grid as coloured cells (viridis, 0 to 100 %), each labelled with
/// the rate and its interval, with a colour bar.
///
/// Writes `stem.png` and `stem.svg` and returns both paths, PNG first.
pub fn heatmap_figure(stem: &Path, map: &HeatMap<'_>) -> Result<Vec<PathBuf>, VizError> {
    if map.x_categories.is_empty() || map.y_categories.is_empty() {
        return Err(input_error(stem, "both settings need at least one value"));
    }
    if map.cells.len() != map.y_categories.len()
        || map.cells.iter().any(|r| r.len() != map.x_categories.len())
    {
        return Err(input_error(
            stem,
            format!(
                "cells must be {} rows of {} values",
                map.y_categories.len(),
                map.x_categories.len()
            ),
        ));
    }
    for (j, row) in map.cells.iter().enumerate() {
        for (i, c) in row.iter().enumerate() {
            if let Some(r) = c {
                check_rate(stem, &format!("cell ({i}, {j})"), r)?;
            }
        }
    }
    output::write_figure(stem, &HeatFigure { map: *map })
}

fn percent(v: f64) -> String {
    format!("{:.0}", 100.0 * v)
}

/// Title and subtitle, centred, in the top `height` pixels of `area`.
fn draw_title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    subtitle: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let centre = Pos::new(HPos::Center, VPos::Center);
    area.draw_text(
        title,
        &TextStyle::from((FONT_FAMILY, 24).into_font()).pos(centre),
        (w as i32 / 2, 22),
    )?;
    if !subtitle.is_empty() {
        area.draw_text(
            subtitle,
            &TextStyle::from((FONT_FAMILY, 16).into_font())
                .color(&RGBColor(80, 80, 80))
                .pos(centre),
            (w as i32 / 2, 50),
        )?;
    }
    Ok(())
}

/// Multi-line text centred on `(x, y)` (the first line's centre), lines 18 px apart.
fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle<'_>,
    (x, y): (i32, i32),
    spacing: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (k, line) in text.split('\n').enumerate() {
        area.draw_text(line, style, (x, y + spacing * k as i32))?;
    }
    Ok(())
}

struct RateFigure<'a> {
    chart: RateChart<'a>,
}

impl RateFigure<'_> {
    fn label_lines(&self) -> usize {
        self.chart
            .categories
            .iter()
            .map(|c| c.split('\n').count())
            .max()
            .unwrap_or(1)
    }
}

impl Figure for RateFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let n = self.chart.categories.len() as u32;
        let widest = self
            .chart
            .categories
            .iter()
            .flat_map(|c| c.split('\n'))
            .map(|l| l.chars().count() as u32)
            .max()
            .unwrap_or(1);
        let per = (9 * widest + 24).max(110);
        let w = (180 + per * n).clamp(900, 3000);
        let legend = if self.chart.series.len() > 1 { 44 } else { 0 };
        (w, 600 + 18 * self.label_lines() as u32 + legend)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let c = &self.chart;
        let (_, h) = root.dim_in_pixel();
        draw_title(root, c.title, c.subtitle)?;
        let legend_h = if c.series.len() > 1 { 44 } else { 0 };
        let body = root.margin(70, legend_h, 0, 0);
        let n = c.categories.len();
        let label_h = 18 * self.label_lines() as u32;
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(30 + label_h + 24)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..1.05)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(2))
            .x_label_formatter(&|_| String::new())
            .y_labels(6)
            .y_label_formatter(&|v| percent(*v))
            .x_desc(c.x_desc)
            .y_desc(c.y_desc)
            .axis_desc_style((FONT_FAMILY, 17))
            .label_style((FONT_FAMILY, 15))
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .draw()?;
        // Category labels under the axis, centred on each category.
        let label_style = TextStyle::from((FONT_FAMILY, 15).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (i, cat) in c.categories.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64, 0.0));
            draw_lines(root, cat, &label_style, (x, y + 16), 18)?;
        }
        let m = c.series.len();
        let spread = if m > 1 {
            (0.6 / m as f64).min(0.18)
        } else {
            0.0
        };
        let cap = if m > 1 { 0.35 * spread } else { 0.06 };
        for (j, s) in c.series.iter().enumerate() {
            let color = PALETTE[j % PALETTE.len()];
            let dx = (j as f64 - (m as f64 - 1.0) / 2.0) * spread;
            if c.connect {
                let mut run: Vec<(f64, f64)> = Vec::new();
                for (i, p) in s.points.iter().enumerate() {
                    match p {
                        Some(r) => run.push((i as f64 + dx, r.rate)),
                        None => {
                            if run.len() > 1 {
                                chart.draw_series(std::iter::once(PathElement::new(
                                    std::mem::take(&mut run),
                                    color.mix(0.6).stroke_width(2),
                                )))?;
                            }
                            run.clear();
                        }
                    }
                }
                if run.len() > 1 {
                    chart.draw_series(std::iter::once(PathElement::new(
                        run,
                        color.mix(0.6).stroke_width(2),
                    )))?;
                }
            }
            for (i, p) in s.points.iter().enumerate() {
                let Some(r) = p else { continue };
                let x = i as f64 + dx;
                if r.violates > 0.0 {
                    draw_hatched_bar(&mut chart, x, r.rate, (0.45 * spread).max(cap * 1.6))?;
                    let (px, py) = chart.backend_coord(&(x, r.hi));
                    root.draw_text(
                        &format!("violates r_s in {}% of runs", percent(r.violates)),
                        &TextStyle::from((FONT_FAMILY, 14).into_font())
                            .color(&UNSAFE)
                            .pos(Pos::new(HPos::Center, VPos::Bottom)),
                        (px, py - 6),
                    )?;
                }
                let bar = color.stroke_width(2);
                chart.draw_series([
                    PathElement::new(vec![(x, r.lo), (x, r.hi)], bar),
                    PathElement::new(vec![(x - cap, r.lo), (x + cap, r.lo)], bar),
                    PathElement::new(vec![(x - cap, r.hi), (x + cap, r.hi)], bar),
                ])?;
                chart.draw_series(std::iter::once(Circle::new((x, r.rate), 6, color.filled())))?;
                if m == 1 {
                    let (_, py) = chart.backend_coord(&(x, r.rate));
                    let (px, _) = chart.backend_coord(&(x + cap, r.rate));
                    root.draw_text(
                        &format!("{}%", percent(r.rate)),
                        &TextStyle::from((FONT_FAMILY, 15).into_font())
                            .pos(Pos::new(HPos::Left, VPos::Center)),
                        (px + 6, py),
                    )?;
                }
            }
        }
        if m > 1 {
            let (w, _) = root.dim_in_pixel();
            let style = TextStyle::from((FONT_FAMILY, 16).into_font())
                .pos(Pos::new(HPos::Left, VPos::Center));
            let widths: Vec<i32> = c
                .series
                .iter()
                .map(|s| {
                    root.estimate_text_size(&s.label, &style)
                        .map(|(w, _)| w as i32)
                })
                .collect::<Result<_, _>>()?;
            let total: i32 = widths.iter().map(|w| 24 + w).sum::<i32>() + 30 * (m as i32 - 1);
            let mut x = (w as i32 - total).max(0) / 2;
            let y = h as i32 - legend_h / 2;
            for (j, (s, tw)) in c.series.iter().zip(&widths).enumerate() {
                let color = PALETTE[j % PALETTE.len()];
                root.draw(&Circle::new((x + 8, y), 6, color.filled()))?;
                root.draw_text(&s.label, &style, (x + 24, y))?;
                x += 24 + tw + 30;
            }
        }
        Ok(())
    }
}

/// Colour of the marks of unsafe points.
const UNSAFE: RGBColor = RGBColor(200, 30, 30);

/// A bar from 0 to `top` at `x`, half-width `hw`, outlined and hatched with diagonal lines in
/// [`UNSAFE`].
fn draw_hatched_bar<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x: f64,
    top: f64,
    hw: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart.draw_series(std::iter::once(Rectangle::new(
        [(x - hw, 0.0), (x + hw, top)],
        UNSAFE.mix(0.08).filled(),
    )))?;
    // Diagonals in pixel space: step 10 px along the bar.
    let (x0, y0) = chart.backend_coord(&(x - hw, 0.0));
    let (x1, y1) = chart.backend_coord(&(x + hw, top));
    let area = chart.plotting_area();
    let (ax, ay) = area.get_base_pixel();
    let w = x1 - x0;
    let mut lines = Vec::new();
    let mut k = y1 - w;
    while k < y0 {
        // A 45° line from (x0, k + w) up to (x1, k), clipped to [y1, y0].
        let (mut xa, mut ya, mut xb, mut yb) = (x0, k + w, x1, k);
        if ya > y0 {
            xa += ya - y0;
            ya = y0;
        }
        if yb < y1 {
            xb -= y1 - yb;
            yb = y1;
        }
        if xa < xb {
            lines.push(((xa - ax, ya - ay), (xb - ax, yb - ay)));
        }
        k += 10;
    }
    let root = area.strip_coord_spec();
    for (a, b) in lines {
        root.draw(&PathElement::new(
            vec![a, b],
            UNSAFE.mix(0.55).stroke_width(1),
        ))?;
    }
    chart.draw_series(std::iter::once(Rectangle::new(
        [(x - hw, 0.0), (x + hw, top)],
        UNSAFE.stroke_width(1),
    )))?;
    Ok(())
}

struct HeatFigure<'a> {
    map: HeatMap<'a>,
}

const COLORBAR: u32 = 150;

impl Figure for HeatFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (nx, ny) = (
            self.map.x_categories.len() as u32,
            self.map.y_categories.len() as u32,
        );
        (
            (260 + COLORBAR + 130 * nx).clamp(800, 3000),
            (230 + 80 * ny).clamp(520, 2400),
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let mp = &self.map;
        let (w, _) = root.dim_in_pixel();
        draw_title(root, mp.title, mp.subtitle)?;
        let body = root.margin(70, 0, 0, 0);
        let (plot, bar) = body.split_horizontally(w - COLORBAR);
        let (nx, ny) = (mp.x_categories.len(), mp.y_categories.len());
        let widest_y = mp
            .y_categories
            .iter()
            .map(|c| c.chars().count() as u32)
            .max()
            .unwrap_or(1);
        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .margin_right(20)
            .x_label_area_size(70)
            .y_label_area_size(50 + 9 * widest_y)
            .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nx.max(2))
            .y_labels(ny.max(2))
            .x_label_formatter(&|_| String::new())
            .y_label_formatter(&|_| String::new())
            .x_desc(mp.x_desc)
            .y_desc(mp.y_desc)
            .axis_desc_style((FONT_FAMILY, 17))
            .label_style((FONT_FAMILY, 15))
            .draw()?;
        for (j, row) in mp.cells.iter().enumerate() {
            for (i, cell) in row.iter().enumerate() {
                let (x, y) = (i as f64, j as f64);
                let fill = cell.map_or(NO_DATA, |r| viridis(r.rate));
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                    fill.filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                    WHITE.stroke_width(2),
                )))?;
                let RGBColor(r, g, b) = fill;
                let luminance =
                    (0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b)) / 255.0;
                let ink = if luminance < 0.5 { WHITE } else { BLACK };
                let (px, py) = chart.backend_coord(&(x, y));
                let big = TextStyle::from((FONT_FAMILY, 18).into_font())
                    .color(&ink)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                let small = TextStyle::from((FONT_FAMILY, 13).into_font())
                    .color(&ink)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                match cell {
                    Some(r) => {
                        root.draw_text(&format!("{}%", percent(r.rate)), &big, (px, py - 10))?;
                        root.draw_text(
                            &format!("[{}, {}] n={}", percent(r.lo), percent(r.hi), r.n),
                            &small,
                            (px, py + 12),
                        )?;
                    }
                    None => root.draw_text("no data", &small, (px, py))?,
                }
            }
        }
        let label = TextStyle::from((FONT_FAMILY, 15).into_font());
        for (i, cat) in mp.x_categories.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64, -0.5));
            root.draw_text(
                cat,
                &label.pos(Pos::new(HPos::Center, VPos::Center)),
                (x, y + 16),
            )?;
        }
        for (j, cat) in mp.y_categories.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(-0.5, j as f64));
            root.draw_text(
                cat,
                &label.pos(Pos::new(HPos::Right, VPos::Center)),
                (x - 8, y),
            )?;
        }
        // Colour bar, 0 to 100 %.
        let (bw, bh) = bar.dim_in_pixel();
        let (top, bottom) = (30i32, bh as i32 - 90);
        let x0 = 20i32;
        let x1 = x0 + 26;
        let steps = 100;
        for k in 0..steps {
            let u0 = k as f64 / steps as f64;
            let y_hi = bottom - ((bottom - top) as f64 * (k + 1) as f64 / steps as f64) as i32;
            let y_lo = bottom - ((bottom - top) as f64 * u0) as i32;
            bar.draw(&Rectangle::new(
                [(x0, y_hi), (x1, y_lo)],
                viridis(u0 + 0.5 / steps as f64).filled(),
            ))?;
        }
        bar.draw(&Rectangle::new(
            [(x0, top), (x1, bottom)],
            BLACK.stroke_width(1),
        ))?;
        for k in 0..=4 {
            let u = k as f64 / 4.0;
            let y = bottom - ((bottom - top) as f64 * u) as i32;
            bar.draw(&PathElement::new(vec![(x1, y), (x1 + 5, y)], BLACK))?;
            bar.draw_text(
                &percent(u),
                &label.pos(Pos::new(HPos::Left, VPos::Center)),
                (x1 + 8, y),
            )?;
        }
        let _ = bw;
        bar.draw_text(
            mp.value_desc,
            &TextStyle::from((FONT_FAMILY, 15).into_font())
                .transform(FontTransform::Rotate270)
                .pos(Pos::new(HPos::Center, VPos::Center)),
            (x1 + 60, (top + bottom) / 2),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rate(k: usize, n: usize) -> Option<Rate> {
        let p = k as f64 / n as f64;
        Some(Rate {
            rate: p,
            lo: (p - 0.1).max(0.0),
            hi: (p + 0.1).min(1.0),
            n,
            violates: if k == n { 1.0 } else { 0.0 },
        })
    }

    #[test]
    fn both_figures_are_written_and_bad_data_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let cats: Vec<String> = ["0", "0.1", "0.3", "1", "3"].map(String::from).to_vec();
        let series = vec![
            RateSeries {
                label: "cbf-cos".into(),
                points: vec![rate(5, 20), rate(8, 20), None, rate(20, 20), rate(0, 20)],
            },
            RateSeries {
                label: "cbf".into(),
                points: vec![rate(1, 20); 5],
            },
        ];
        let chart = RateChart {
            title: "success rate vs c",
            subtitle: "20 runs per point",
            x_desc: "c",
            y_desc: "success rate (%)",
            categories: &cats,
            series: &series,
            connect: true,
        };
        let files = rate_figure(&dir.path().join("rates"), &chart).unwrap();
        assert!(files.iter().all(|f| f.metadata().unwrap().len() > 1000));
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("success rate vs c") && svg.contains("cbf-cos"));
        let cells = vec![vec![rate(1, 4), None], vec![rate(4, 4), rate(2, 4)]];
        let two: Vec<String> = vec!["a".into(), "b".into()];
        let map = HeatMap {
            title: "t",
            subtitle: "",
            x_desc: "x",
            y_desc: "y",
            x_categories: &two,
            y_categories: &two,
            cells: &cells,
            value_desc: "success rate (%)",
        };
        heatmap_figure(&dir.path().join("heat"), &map).unwrap();
        let bad = vec![RateSeries {
            label: "x".into(),
            points: vec![Some(Rate {
                rate: 1.5,
                lo: 0.0,
                hi: 1.0,
                n: 1,
                violates: 0.0,
            })],
        }];
        let e = rate_figure(
            &dir.path().join("bad"),
            &RateChart {
                categories: &cats[..1],
                series: &bad,
                ..chart
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("rate 1.5"), "{e}");
        assert!(!dir.path().join("bad.png").exists());
    }
}
