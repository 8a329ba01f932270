//! The rate figure: a rate per category and series with its interval bar.

use super::*;

pub(super) struct RateFigure<'a> {
    pub(super) chart: RateChart<'a>,
}

impl RateFigure<'_> {
    /// Whether some point's runs violate r_s (then the legend explains the hatched bars).
    fn any_violation(&self) -> bool {
        self.chart
            .series
            .iter()
            .flat_map(|s| s.points.iter().flatten())
            .any(|r| r.violates > 0.0)
    }

    /// The legend's height: a row when there are several series or hatched bars.
    fn legend_height(&self) -> u32 {
        if self.chart.series.len() > 1 || self.any_violation() {
            44
        } else {
            0
        }
    }

    pub(super) fn label_lines(&self) -> usize {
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
        (
            w,
            600 + 18 * self.label_lines() as u32 + self.legend_height(),
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let c = &self.chart;
        draw_title(root, c.title, c.subtitle)?;
        let legend_h = self.legend_height() as i32;
        let body = root.margin(70, legend_h, 0, 0);
        let mut chart = self.build_axes(&body)?;
        self.draw_category_labels(root, &chart)?;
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
                draw_connecting_lines(&mut chart, s, dx, color)?;
            }
            let marks = Marks {
                dx,
                spread,
                cap,
                color,
                label_values: m == 1,
                label_violations: m <= 3,
            };
            draw_marks(root, &mut chart, s, &marks)?;
        }
        if legend_h > 0 {
            self.draw_legend(root, legend_h)?;
        }
        if !self.x_desc_fits(&body)? {
            self.draw_long_x_desc(root, legend_h)?;
        }
        Ok(())
    }
}

/// How one series' marks are placed and drawn.
pub(super) struct Marks {
    /// Sideways offset of the series within a category.
    pub(super) dx: f64,
    /// Sideways spread between series (0 with one series).
    pub(super) spread: f64,
    /// Half-width of the interval bar's caps.
    pub(super) cap: f64,
    pub(super) color: RGBColor,
    /// Write the rate in per cent next to each point (one series only).
    pub(super) label_values: bool,
    /// Write "violates r_s in N % of runs" over each hatched bar (few series only: with many,
    /// the labels would overlap; the legend explains the bars and their height is the share).
    pub(super) label_violations: bool,
}

type RateChartContext<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl RateFigure<'_> {
    /// The axes and the mesh: categories along x, 0 to 105 % along y.
    fn build_axes<'b, DB: DrawingBackend>(
        &self,
        body: &'b DrawingArea<DB, Shift>,
    ) -> Result<RateChartContext<'b, DB>, DrawingAreaErrorKind<DB::ErrorType>>
    where
        DB::ErrorType: 'static,
    {
        let c = &self.chart;
        let n = c.categories.len();
        let label_h = 18 * self.label_lines() as u32;
        // A description too long for one line is drawn in two by `draw_long_x_desc`.
        let x_desc = if self.x_desc_fits(body)? {
            c.x_desc
        } else {
            ""
        };
        let mut chart = ChartBuilder::on(body)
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
            .x_desc(x_desc)
            .y_desc(c.y_desc)
            .axis_desc_style((FONT_FAMILY, 17))
            .label_style((FONT_FAMILY, 15))
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .draw()?;
        Ok(chart)
    }

    /// Whether the x description fits on one line at the axis font.
    fn x_desc_fits<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<bool, DrawingAreaErrorKind<DB::ErrorType>> {
        let (w, _) = area.dim_in_pixel();
        let style = TextStyle::from((FONT_FAMILY, 17).into_font());
        Ok(area.estimate_text_size(self.chart.x_desc, &style)?.0 + 40 <= w)
    }

    /// A long x description in two centred lines at the bottom of the plot area (above the
    /// legend), split at the space nearest the middle.
    fn draw_long_x_desc<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        legend_h: i32,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let d = self.chart.x_desc;
        let mid = d.len() / 2;
        let cut = d
            .char_indices()
            .filter(|(_, c)| *c == ' ')
            .map(|(i, _)| i)
            .min_by_key(|&i| i.abs_diff(mid))
            .unwrap_or(mid);
        let (a, b) = d.split_at(cut);
        let (w, h) = root.dim_in_pixel();
        let mut size = 16;
        loop {
            let style = TextStyle::from((FONT_FAMILY, size).into_font());
            let widest = root
                .estimate_text_size(a, &style)?
                .0
                .max(root.estimate_text_size(b.trim_start(), &style)?.0);
            if widest + 24 <= w || size <= 9 {
                break;
            }
            size -= 1;
        }
        let style = TextStyle::from((FONT_FAMILY, size).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        let y = h as i32 - legend_h - 12;
        root.draw_text(a, &style, (w as i32 / 2, y - 18))?;
        root.draw_text(b.trim_start(), &style, (w as i32 / 2, y))?;
        Ok(())
    }

    /// Category labels under the axis, centred on each category.
    fn draw_category_labels<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        chart: &RateChartContext<'_, DB>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let label_style = TextStyle::from((FONT_FAMILY, 15).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (i, cat) in self.chart.categories.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64, 0.0));
            draw_lines(root, cat, &label_style, (x, y + 16), 18)?;
        }
        Ok(())
    }

    /// The legend of several series along the bottom, centred.
    fn draw_legend<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        legend_h: i32,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let c = &self.chart;
        let (w, h) = root.dim_in_pixel();
        let mut size = 16;
        // One series needs no entry of its own; the hatched bars always get one.
        let mut labels: Vec<&str> = if c.series.len() > 1 {
            c.series.iter().map(|s| s.label.as_str()).collect()
        } else {
            Vec::new()
        };
        let n_series = labels.len();
        if self.any_violation() {
            labels.push(HATCH_LABEL);
        }
        // A smaller font when the entries do not fit in one row.
        let (style, widths, total) = loop {
            let style = TextStyle::from((FONT_FAMILY, size).into_font())
                .pos(Pos::new(HPos::Left, VPos::Center));
            let widths: Vec<i32> = labels
                .iter()
                .map(|l| root.estimate_text_size(l, &style).map(|(w, _)| w as i32))
                .collect::<Result<_, _>>()?;
            let total: i32 =
                widths.iter().map(|w| 24 + w).sum::<i32>() + 30 * (labels.len() as i32 - 1);
            if total + 16 <= w as i32 || size <= 12 {
                break (style, widths, total);
            }
            size -= 1;
        };
        let mut x = (w as i32 - total).max(0) / 2;
        let y = h as i32 - legend_h / 2;
        for (j, (label, tw)) in labels.iter().zip(&widths).enumerate() {
            if j < n_series {
                let color = PALETTE[j % PALETTE.len()];
                root.draw(&Circle::new((x + 8, y), 6, color.filled()))?;
            } else {
                root.draw(&Rectangle::new(
                    [(x + 1, y - 8), (x + 15, y + 8)],
                    UNSAFE.mix(0.08).filled(),
                ))?;
                for k in [-4, 2, 8] {
                    root.draw(&PathElement::new(
                        vec![(x + 1, y + k + 4), (x + 9 + k.min(6), y - 4 - k.min(0))],
                        UNSAFE.mix(0.55).stroke_width(1),
                    ))?;
                }
                root.draw(&Rectangle::new(
                    [(x + 1, y - 8), (x + 15, y + 8)],
                    UNSAFE.stroke_width(1),
                ))?;
            }
            root.draw_text(label, &style, (x + 24, y))?;
            x += 24 + tw + 30;
        }
        Ok(())
    }
}

/// The line through a series' consecutive points (broken where a category has no data).
fn draw_connecting_lines<DB: DrawingBackend>(
    chart: &mut RateChartContext<'_, DB>,
    s: &RateSeries,
    dx: f64,
    color: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}

/// A series' points: the hatched bar and note of unsafe points, the interval bar with caps, the
/// point, and its value when `marks.label_values`.
fn draw_marks<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &mut RateChartContext<'_, DB>,
    s: &RateSeries,
    marks: &Marks,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let Marks {
        dx,
        spread,
        cap,
        color,
        label_values,
        label_violations,
    } = *marks;
    for (i, p) in s.points.iter().enumerate() {
        let Some(r) = p else { continue };
        let x = i as f64 + dx;
        if r.violates > 0.0 {
            // The bar's height is the share of runs that violate r_s, not the rate.
            draw_hatched_bar(chart, x, r.violates, (0.45 * spread).max(cap * 1.6))?;
        }
        if r.violates > 0.0 && label_violations {
            let (px, py) = chart.backend_coord(&(x, r.hi.max(r.violates)));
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
        if label_values {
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
    Ok(())
}

/// The legend entry of the hatched bars.
pub(super) const HATCH_LABEL: &str = "hatched: share of runs below r_s − 1e-6 m";

/// Colour of the marks of unsafe points.
pub(super) const UNSAFE: RGBColor = RGBColor(200, 30, 30);

/// A bar from 0 to `top` at `x`, half-width `hw`, outlined and hatched with diagonal lines in
/// [`UNSAFE`].
pub(super) fn draw_hatched_bar<DB: DrawingBackend>(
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
