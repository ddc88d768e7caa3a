//! Plots (PNG and SVG) with plotters: a column of line-chart panels.
//!
//! Text uses the embedded DejaVu Sans of [`pmsm_output`] (one font file in the repository,
//! licence beside it). PNG is rendered into an RGB buffer and encoded in memory, so it can be
//! written atomically.

use plotters::prelude::*;

use crate::error::TuneError;

const FAMILY: &str = pmsm_output::FONT_FAMILY;

fn register_font() -> Result<(), TuneError> {
    Ok(pmsm_output::register_font()?)
}

/// One line.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
}

/// One panel.
pub struct Panel {
    /// Caption.
    pub caption: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// Y-axis label with unit.
    pub y_label: String,
    /// Logarithmic y axis (all values must be > 0; else linear).
    pub log_y: bool,
    /// Lines.
    pub series: Vec<Series>,
}

fn err<E: std::fmt::Debug>(e: E) -> TuneError {
    TuneError::Output(pmsm_output::OutputError::draw(e))
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        (lo - 1.0, hi + 1.0)
    } else {
        (lo, hi)
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    panels: &[Panel],
) -> Result<(), TuneError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FAMILY, 20)).map_err(err)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas) {
        let series: Vec<(Vec<(f64, f64)>, &Series)> = panel
            .series
            .iter()
            .map(|s| (pmsm_output::decimate_min_max(s.points.iter().copied(), 800), s))
            .collect();
        let (x0, x1) = range(series.iter().flat_map(|(p, _)| p.iter().map(|q| q.0)));
        let (y0, y1) = range(series.iter().flat_map(|(p, _)| p.iter().map(|q| q.1)));
        let mut b = ChartBuilder::on(&area);
        b.caption(&panel.caption, (FAMILY, 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(70);
        macro_rules! finish {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .label_style((FAMILY, 12))
                    .axis_desc_style((FAMILY, 13))
                    .draw()
                    .map_err(err)?;
                for (pts, s) in &series {
                    let c = s.color;
                    chart
                        .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(1)))
                        .map_err(err)?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                        });
                }
                pmsm_output::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
                    .map_err(err)?;
            }};
        }
        if panel.log_y && y0 > 0.0 {
            finish!(b.build_cartesian_2d(x0..x1, (y0 * 0.9..y1 * 1.1).log_scale()).map_err(err)?);
        } else {
            let pad = 0.05 * (y1 - y0);
            finish!(b.build_cartesian_2d(x0..x1, y0 - pad..y1 + pad).map_err(err)?);
        }
    }
    root.present().map_err(err)
}

/// Renders the panels as SVG and PNG (`width` × `panel_height`·n pixels).
pub fn render(
    title: &str,
    panels: &[Panel],
    width: u32,
    panel_height: u32,
) -> Result<(String, Vec<u8>), TuneError> {
    register_font()?;
    let size = (width, panel_height * panels.len().max(1) as u32 + 30);
    let mut svg = String::new();
    draw(SVGBackend::with_string(&mut svg, size).into_drawing_area(), title, panels)?;
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    draw(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(), title, panels)?;
    let out = pmsm_output::png_from_rgb(&rgb, size.0, size.1)?;
    Ok((svg, out))
}
