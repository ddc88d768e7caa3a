//! Figures: a grid of time-series panels, rendered to PNG and SVG with plotters.
//!
//! Text is drawn with DejaVu Sans, embedded in the binary by `pmsm-output`
//! (`crates/output/assets/DejaVuSans.ttf`, licence beside it) and registered with plotters'
//! `ab_glyph` font backend, so rendering needs no system font package. PNG output is rendered
//! into an RGB buffer and encoded in memory, so that it can be written atomically like every
//! other output.
//!
//! Long traces are decimated before drawing ([`pmsm_output::decimate_min_max`]): each pixel-wide bucket
//! of samples is replaced by its minimum and maximum, in time order, so a command that
//! chatters between two levels still fills its band instead of being aliased away.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{CliError, Result};

/// The family name of the embedded plot font ([`pmsm_output::register_font`]).
const FAMILY: &str = pmsm_output::FONT_FAMILY;

fn register_font() -> Result<()> {
    Ok(pmsm_output::register_font()?)
}

/// One line in a panel.
#[derive(Clone, Debug)]
pub struct Series<'a> {
    /// Legend text.
    pub label: String,
    /// Time axis, s.
    pub t: &'a [f64],
    /// Values (unit given by the panel's `y_label`); non-finite values are skipped.
    pub y: &'a [f64],
    /// Line colour.
    pub color: RGBColor,
}

/// One panel (subplot).
#[derive(Clone, Debug)]
pub struct Panel<'a> {
    /// Caption above the panel, e.g. `"(a) Position response of P-PI"`.
    pub caption: String,
    /// Y-axis label with unit, e.g. `"θ (rad)"`.
    pub y_label: String,
    /// The lines drawn.
    pub series: Vec<Series<'a>>,
}

/// A figure: panels laid out row-major on a `rows × cols` grid.
#[derive(Clone, Debug)]
pub struct Figure<'a> {
    /// Title across the top.
    pub title: String,
    /// Number of columns of the grid (rows follow from the panel count).
    pub cols: usize,
    /// Panels, row-major.
    pub panels: Vec<Panel<'a>>,
    /// Size of one panel in pixels (width, height).
    pub panel_size: (u32, u32),
}

impl Figure<'_> {
    fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.cols.max(1))
    }

    /// Total size in pixels (width, height), including the title band.
    pub fn size(&self) -> (u32, u32) {
        let (w, h) = self.panel_size;
        (w * self.cols.max(1) as u32, h * self.rows() as u32 + TITLE_BAND)
    }
}

const TITLE_BAND: u32 = 40;

/// Finite (min, max) over all series of a panel, padded by 5 % (or ±1 for a flat line).
fn y_range(panel: &Panel<'_>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        for &v in s.y.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn t_range(panel: &Panel<'_>) -> (f64, f64) {
    let lo = panel.series.iter().filter_map(|s| s.t.first()).fold(f64::INFINITY, |a, &b| a.min(b));
    let hi =
        panel.series.iter().filter_map(|s| s.t.last()).fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    if lo.is_finite() && hi.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

fn draw_err<E: std::fmt::Debug>(e: E) -> CliError {
    CliError::Output(pmsm_output::OutputError::draw(e))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure<'_>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let (title_area, grid) = root.split_vertically(TITLE_BAND);
    // ~0.55 em per character at 20 px: shorten a title that would not fit the width.
    let max_chars = (fig.size().0 as usize * 10 / 110).max(8);
    let title: String = if fig.title.chars().count() > max_chars {
        fig.title.chars().take(max_chars - 1).chain(std::iter::once('…')).collect()
    } else {
        fig.title.clone()
    };
    title_area.titled(&title, (FAMILY, 20).into_font().color(&BLACK)).map_err(draw_err)?;
    let cells = grid.split_evenly((fig.rows(), fig.cols.max(1)));
    let plot_width = fig.panel_size.0.saturating_sub(90).max(10) as usize;
    for (panel, area) in fig.panels.iter().zip(cells) {
        let (t0, t1) = t_range(panel);
        let (y0, y1) = y_range(panel);
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.caption, (FAMILY, 15))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(62)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(panel.y_label.as_str())
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(draw_err)?;
        for s in &panel.series {
            let pts = pmsm_output::decimate_min_max(
                s.t.iter().copied().zip(s.y.iter().copied()),
                plot_width,
            );
            let color = s.color;
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(1)))
                .map_err(draw_err)?
                .label(s.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        if panel.series.len() > 1 {
            pmsm_output::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)
                .map_err(draw_err)?;
        }
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// Renders the figure as an SVG document.
pub fn render_svg(fig: &Figure<'_>) -> Result<String> {
    register_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
        draw(root, fig)?;
    }
    Ok(svg)
}

/// Renders the figure as a PNG image (8-bit RGB).
pub fn render_png(fig: &Figure<'_>) -> Result<Vec<u8>> {
    register_font()?;
    let (w, h) = fig.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(root, fig)?;
    }
    Ok(pmsm_output::png_from_rgb(&rgb, w, h)?)
}

/// One curve of an [`XyPanel`]: `points` (x, y), drawn as a line, or as markers with
/// `markers` (a predicted point, a crossing).
#[derive(Clone, Debug)]
pub struct XySeries {
    /// Legend text.
    pub label: String,
    /// The points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Draw markers instead of a line.
    pub markers: bool,
}

/// A panel of y against x (a Bode magnitude or phase, a Nyquist plane).
#[derive(Clone, Debug)]
pub struct XyPanel {
    /// Caption above the panel.
    pub caption: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// Y-axis label with unit.
    pub y_label: String,
    /// Logarithmic x axis (frequency).
    pub log_x: bool,
    /// The curves.
    pub series: Vec<XySeries>,
}

/// A figure of [`XyPanel`]s in one column.
#[derive(Clone, Debug)]
pub struct XyFigure {
    /// Title across the top.
    pub title: String,
    /// The panels, top to bottom.
    pub panels: Vec<XyPanel>,
    /// Size of one panel in pixels (width, height).
    pub panel_size: (u32, u32),
}

impl XyFigure {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.panel_size;
        (w, h * self.panels.len().max(1) as u32 + TITLE_BAND)
    }
}

/// Finite (min, max) of one coordinate over all series, padded by 5 % (±1 when flat).
fn xy_range(panel: &XyPanel, pick: fn(&(f64, f64)) -> f64, log: bool) -> (f64, f64) {
    let vals = panel.series.iter().flat_map(|s| s.points.iter().map(pick));
    let (lo, hi) = vals
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !(lo.is_finite() && hi.is_finite()) {
        return if log { (1.0, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        return if hi > lo { (lo, hi) } else { (lo / 2.0, hi * 2.0) };
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw_xy_panel<'a, DB: DrawingBackend + 'a, X>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, plotters::coord::types::RangedCoordf64>>,
    panel: &XyPanel,
) -> Result<()>
where
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style((FAMILY, 12))
        .axis_desc_style((FAMILY, 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)?;
    for s in &panel.series {
        let color = s.color;
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!panel.log_x || *x > 0.0))
            .collect();
        let anno = if s.markers {
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 5, color.filled())))
                .map_err(draw_err)?
        } else {
            chart.draw_series(LineSeries::new(pts, color.stroke_width(2))).map_err(draw_err)?
        };
        anno.label(s.label.as_str()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
        });
    }
    pmsm_output::draw_legend(chart, SeriesLabelPosition::LowerLeft).map_err(draw_err)?;
    Ok(())
}

fn draw_xy<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &XyFigure) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let (title_area, grid) = root.split_vertically(TITLE_BAND);
    title_area.titled(&fig.title, (FAMILY, 18).into_font().color(&BLACK)).map_err(draw_err)?;
    let cells = grid.split_evenly((fig.panels.len().max(1), 1));
    for (panel, area) in fig.panels.iter().zip(cells) {
        let (x0, x1) = xy_range(panel, |p| p.0, panel.log_x);
        let (y0, y1) = xy_range(panel, |p| p.1, false);
        let mut b = ChartBuilder::on(&area);
        b.caption(&panel.caption, (FAMILY, 15))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(62);
        if panel.log_x {
            let mut chart = b.build_cartesian_2d((x0..x1).log_scale(), y0..y1).map_err(draw_err)?;
            draw_xy_panel(&mut chart, panel)?;
        } else {
            let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(draw_err)?;
            draw_xy_panel(&mut chart, panel)?;
        }
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// Renders an [`XyFigure`] as (PNG, SVG).
pub fn render_xy(fig: &XyFigure) -> Result<(Vec<u8>, String)> {
    register_font()?;
    let (w, h) = fig.size();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_xy(root, fig)?;
    }
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_xy(root, fig)?;
    }
    Ok((pmsm_output::png_from_rgb(&rgb, w, h)?, svg))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo<'a>(t: &'a [f64], a: &'a [f64], b: &'a [f64]) -> Figure<'a> {
        let panel = |c: &str| Panel {
            caption: c.to_string(),
            y_label: "θ (rad)".into(),
            series: vec![
                Series { label: "θ_d".into(), t, y: a, color: pmsm_output::PALETTE[1] },
                Series { label: "θ".into(), t, y: b, color: pmsm_output::PALETTE[0] },
            ],
        };
        Figure {
            title: "Demo".into(),
            cols: 2,
            panels: vec![panel("(a)"), panel("(b)"), panel("(c)")],
            panel_size: (300, 200),
        }
    }

    fn signals() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..5000).map(|k| k as f64 * 1e-3).collect();
        let a: Vec<f64> = t.iter().map(|&x| if x % 2.0 < 1.0 { 4.0 } else { 0.0 }).collect();
        let b: Vec<f64> = t.iter().map(|&x| 4.0 * (1.0 - (-5.0 * (x % 1.0)).exp())).collect();
        (t, a, b)
    }

    #[test]
    fn png_is_valid_and_has_the_figure_size() {
        let (t, a, b) = signals();
        let fig = demo(&t, &a, &b);
        let bytes = render_png(&fig).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let dec = png::Decoder::new(std::io::Cursor::new(&bytes));
        let reader = dec.read_info().unwrap();
        let info = reader.info();
        // 2 columns × 300 px; 2 rows × 200 px + title band.
        assert_eq!((info.width, info.height), (600, 400 + TITLE_BAND));
    }

    #[test]
    fn png_has_dark_text_pixels_in_the_title_band() {
        // The title is drawn with the embedded font: some pixels of the band are not white.
        let (t, a, b) = signals();
        let fig = demo(&t, &a, &b);
        let bytes = render_png(&fig).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes)).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        let band = &buf[..(600 * TITLE_BAND as usize * 3)];
        let dark = band.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count();
        assert!(dark > 20, "no text drawn in the title band ({dark} dark pixels)");
    }

    #[test]
    fn svg_is_a_complete_document_with_captions() {
        let (t, a, b) = signals();
        let fig = demo(&t, &a, &b);
        let svg = render_svg(&fig).unwrap();
        assert!(svg.trim_start().starts_with("<svg"), "{}", &svg[..60]);
        assert!(svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("Demo") && svg.contains("(c)"));
        assert_eq!(svg.matches("<svg").count(), 1);
    }

    #[test]
    fn flat_and_empty_panels_get_a_usable_range() {
        let t = [0.0, 1.0];
        let y = [3.0, 3.0];
        let p = Panel {
            caption: String::new(),
            y_label: String::new(),
            series: vec![Series { label: String::new(), t: &t, y: &y, color: BLACK }],
        };
        assert_eq!(y_range(&p), (2.0, 4.0));
        let empty = Panel { caption: String::new(), y_label: String::new(), series: vec![] };
        assert_eq!(y_range(&empty), (-1.0, 1.0));
        assert_eq!(t_range(&empty), (0.0, 1.0));
    }
}
