//! The heat map: a rate over a two-setting grid, with a colour bar.

use super::*;

pub(super) struct HeatFigure<'a> {
    pub(super) map: HeatMap<'a>,
}

pub(super) const COLORBAR: u32 = 150;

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
        draw_cells(root, &mut chart, mp)?;
        draw_category_labels(root, &chart, mp)?;
        draw_colour_bar(&bar, mp.value_desc)?;
        Ok(())
    }
}

type HeatChartContext<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Every cell: filled with its rate's colour (grey without data), outlined white, labelled with
/// the rate and its interval in black or white, whichever reads better on the fill.
fn draw_cells<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &mut HeatChartContext<'_, DB>,
    mp: &HeatMap<'_>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}

/// The category labels under the x axis and left of the y axis.
fn draw_category_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &HeatChartContext<'_, DB>,
    mp: &HeatMap<'_>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}

/// The colour bar, 0 to 100 %, with ticks and the value's description.
fn draw_colour_bar<DB: DrawingBackend>(bar: &DrawingArea<DB, Shift>, value_desc: &str) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let label = TextStyle::from((FONT_FAMILY, 15).into_font());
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
        value_desc,
        &TextStyle::from((FONT_FAMILY, 15).into_font())
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Center)),
        (x1 + 60, (top + bottom) / 2),
    )?;
    Ok(())
}
