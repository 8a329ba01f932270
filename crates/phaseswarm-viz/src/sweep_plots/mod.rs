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

mod heatmap;
mod rates;

use heatmap::*;
use rates::*;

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
    /// with a share above 0 gets a hatched bar of that height (explained in the legend), labelled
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
    // A long title or subtitle gets a smaller font rather than being cut at both edges.
    let fit =
        |text: &str, size: u32, min: u32| -> Result<u32, DrawingAreaErrorKind<DB::ErrorType>> {
            let mut size = size;
            while size > min {
                let style = TextStyle::from((FONT_FAMILY, size).into_font());
                let (tw, _) = area.estimate_text_size(text, &style)?;
                if tw + 24 <= w {
                    break;
                }
                size -= 1;
            }
            Ok(size)
        };
    area.draw_text(
        title,
        &TextStyle::from((FONT_FAMILY, fit(title, 24, 12)?).into_font()).pos(centre),
        (w as i32 / 2, 22),
    )?;
    if !subtitle.is_empty() {
        let grey = RGBColor(80, 80, 80);
        let size = fit(subtitle, 16, 12)?;
        let style = TextStyle::from((FONT_FAMILY, size).into_font());
        if area.estimate_text_size(subtitle, &style)?.0 + 24 <= w {
            area.draw_text(
                subtitle,
                &style.color(&grey).pos(centre),
                (w as i32 / 2, 50),
            )?;
        } else {
            // Two lines, split at the space nearest the middle.
            let mid = subtitle.len() / 2;
            let cut = subtitle
                .char_indices()
                .filter(|(_, c)| *c == ' ')
                .map(|(i, _)| i)
                .min_by_key(|&i| i.abs_diff(mid))
                .unwrap_or(mid);
            let (a, b) = subtitle.split_at(cut);
            let b = b.trim_start();
            let longer = if a.len() >= b.len() { a } else { b };
            let style = TextStyle::from((FONT_FAMILY, fit(longer, 15, 9)?).into_font())
                .color(&grey)
                .pos(centre);
            area.draw_text(a, &style, (w as i32 / 2, 44))?;
            area.draw_text(b, &style, (w as i32 / 2, 61))?;
        }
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
    let (w, _) = area.dim_in_pixel();
    for (k, line) in text.split('\n').enumerate() {
        // Kept inside the picture: a wide label under the first or last category is moved
        // inwards instead of being cut at the edge.
        let (tw, _) = area.estimate_text_size(line, style)?;
        let half = tw as i32 / 2 + 4;
        let cx = if 2 * half >= w as i32 {
            w as i32 / 2
        } else {
            x.clamp(half, w as i32 - half)
        };
        area.draw_text(line, style, (cx, y + spacing * k as i32))?;
    }
    Ok(())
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
