//! Box plots (a metric per controller) and a scatter plot (a metric against a sampled
//! parameter), as PNG and SVG.
//!
//! Text uses the embedded DejaVu Sans of [`pmsm_output`] (the same font and family name as
//! the CLI's figures), so no system font is needed.
//!
//! Box: 25–75 % quantiles with the median; whiskers: 5 % and 95 % (the summary's
//! quantiles, type 7); cross: the worst case. When the positive values of a plot span more
//! than a factor 100, the axis shows log₁₀ of the value (the label says so).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::summary::quantile;
use pmsm_output::{OutputError, PALETTE};

const FAMILY: &str = pmsm_output::FONT_FAMILY;

fn register_font() -> Result<(), OutputError> {
    pmsm_output::register_font()
}

fn color(i: usize) -> RGBColor {
    PALETTE.get(i % PALETTE.len()).copied().unwrap_or(BLACK)
}

/// A rendered plot.
pub struct Rendered {
    /// PNG file bytes.
    pub png: Vec<u8>,
    /// SVG document.
    pub svg: String,
}

type DrawPng<'a> = &'a dyn Fn(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), OutputError>;
type DrawSvg<'a> = &'a dyn Fn(DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), OutputError>;

fn err<E: std::fmt::Debug>(e: E) -> OutputError {
    OutputError::draw(e)
}

fn render(
    size: (u32, u32),
    draw: DrawPng<'_>,
    draw_svg: DrawSvg<'_>,
) -> Result<Rendered, OutputError> {
    register_font()?;
    let (w, h) = size;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(root)?;
    }
    let png_bytes = pmsm_output::png_from_rgb(&buf, w, h)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw_svg(root)?;
    }
    Ok(Rendered { png: png_bytes, svg })
}

/// Whether to plot log₁₀ of `values`: all positive and spanning more than 100×.
fn use_log(values: &[&[f64]]) -> bool {
    let all = values.iter().flat_map(|v| v.iter());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &x in all {
        if x <= 0.0 {
            return false;
        }
        lo = lo.min(x);
        hi = hi.max(x);
    }
    hi > 0.0 && hi / lo > 100.0
}

struct BoxStats {
    q05: f64,
    q25: f64,
    med: f64,
    q75: f64,
    q95: f64,
    worst: f64,
}

fn box_stats(sorted: &[f64], log: bool) -> Option<BoxStats> {
    let t = |x: f64| if log { x.log10() } else { x };
    Some(BoxStats {
        q05: t(quantile(sorted, 0.05)?),
        q25: t(quantile(sorted, 0.25)?),
        med: t(quantile(sorted, 0.5)?),
        q75: t(quantile(sorted, 0.75)?),
        q95: t(quantile(sorted, 0.95)?),
        worst: t(*sorted.last()?),
    })
}

fn draw_boxes<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    labels: &[String],
    sorted: &[Vec<f64>],
) -> Result<(), OutputError> {
    root.fill(&WHITE).map_err(err)?;
    let log = use_log(&sorted.iter().map(|v| v.as_slice()).collect::<Vec<_>>());
    let stats: Vec<Option<BoxStats>> = sorted.iter().map(|v| box_stats(v, log)).collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in stats.iter().flatten() {
        lo = lo.min(s.q05);
        hi = hi.max(s.worst);
    }
    if !lo.is_finite() {
        lo = 0.0;
        hi = 1.0;
    }
    let pad = ((hi - lo) * 0.08).max(1e-12 * hi.abs().max(1.0));
    let n = labels.len().max(1);
    let y_label = if log { format!("log10 of {y_label}") } else { y_label.to_string() };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(70)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), (lo - pad)..(hi + pad))
        .map_err(err)?;
    let names = labels.to_vec();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n + 1)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .draw()
        .map_err(err)?;
    for (i, s) in stats.iter().enumerate() {
        let Some(s) = s else { continue };
        let x = i as f64;
        let c = color(i);
        let w = 0.3;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - w, s.q25), (x + w, s.q75)],
                c.mix(0.25).filled(),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - w, s.q25), (x + w, s.q75)],
                c.stroke_width(2),
            )))
            .map_err(err)?;
        let seg = |a: (f64, f64), b: (f64, f64), width: u32| {
            PathElement::new(vec![a, b], c.stroke_width(width))
        };
        chart
            .draw_series([
                seg((x - w, s.med), (x + w, s.med), 3),
                seg((x, s.q75), (x, s.q95), 1),
                seg((x, s.q25), (x, s.q05), 1),
                seg((x - w / 2.0, s.q95), (x + w / 2.0, s.q95), 1),
                seg((x - w / 2.0, s.q05), (x + w / 2.0, s.q05), 1),
            ])
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Cross::new((x, s.worst), 5, c.stroke_width(2))))
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// A box plot of one metric per group (`sorted[g]` sorted ascending, finite).
pub fn box_plot(
    title: &str,
    y_label: &str,
    labels: &[String],
    sorted: &[Vec<f64>],
) -> Result<Rendered, OutputError> {
    let width = (160 * labels.len() as u32 + 160).clamp(640, 2400);
    render((width, 480), &|root| draw_boxes(root, title, y_label, labels, sorted), &|root| {
        draw_boxes(root, title, y_label, labels, sorted)
    })
}

fn draw_scatter<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    labels: &[String],
    points: &[&[(f64, f64)]],
) -> Result<(), OutputError> {
    root.fill(&WHITE).map_err(err)?;
    let ys: Vec<Vec<f64>> = points.iter().map(|p| p.iter().map(|q| q.1).collect()).collect();
    let log = use_log(&ys.iter().map(|v| v.as_slice()).collect::<Vec<_>>());
    let t = |y: f64| if log { y.log10() } else { y };
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in points.iter().flat_map(|p| p.iter()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(t(y));
        y1 = y1.max(t(y));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let px = ((x1 - x0) * 0.05).max(1e-12 * x1.abs().max(1e-300));
    let py = ((y1 - y0) * 0.05).max(1e-12 * y1.abs().max(1e-300));
    let y_label = if log { format!("log10 of {y_label}") } else { y_label.to_string() };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .draw()
        .map_err(err)?;
    for (i, (pts, label)) in points.iter().zip(labels).enumerate() {
        let c = color(i);
        chart
            .draw_series(pts.iter().map(|&(x, y)| Circle::new((x, t(y)), 2, c.mix(0.6).filled())))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FAMILY, 13))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A scatter plot of `points[g]` = (parameter, metric) per group.
pub fn scatter_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    labels: &[String],
    points: &[&[(f64, f64)]],
) -> Result<Rendered, OutputError> {
    render(
        (800, 520),
        &|root| draw_scatter(root, title, x_label, y_label, labels, points),
        &|root| draw_scatter(root, title, x_label, y_label, labels, points),
    )
}
