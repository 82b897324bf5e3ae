//! Log–log line charts (one curve per quantity) to PNG or SVG, drawn with plotters and the
//! shipped DejaVu font.

use crate::output::{plot_err, register_font};
use crate::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One curve: points (x, y); points with x ≤ 0 or y ≤ 0 cannot be drawn on log axes and are
/// left out (the CSV/JSON still has them).
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
}

/// One chart panel with log x and log y.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// x-axis label with its unit.
    pub x_label: String,
    /// y-axis label with its unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Optional horizontal guide line (e.g. a target error) with its label.
    pub guide: Option<(f64, String)>,
}

/// Write the panels side by side as a PNG of `width × height` pixels (atomically).
pub fn write_png(path: &Path, panels: &[Panel], width: u32, height: u32) -> Result<()> {
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        draw(&root, panels)?;
        root.present().map_err(plot_err)?;
    }
    crate::image::png::write_rgb8_bytes(path, width as usize, height as usize, buf)
}

/// Write the panels side by side as an SVG (atomically).
pub fn write_svg(path: &Path, panels: &[Panel], width: u32, height: u32) -> Result<()> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (width, height)).into_drawing_area();
        draw(&root, panels)?;
        root.present().map_err(plot_err)?;
    }
    crate::io::write_atomic(path, s.as_bytes())
}

fn positive_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    if hi / lo < 10.0 {
        let m = (hi * lo).sqrt();
        return (m / 4.0, m * 4.0);
    }
    (lo / 1.5, hi * 1.5)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, panels: &[Panel]) -> Result<()> {
    register_font();
    root.fill(&WHITE).map_err(plot_err)?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, p) in areas.iter().zip(panels) {
        let pts = || p.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = positive_range(pts().map(|q| q.0));
        let (y0, y1) = positive_range(pts().map(|q| q.1).chain(p.guide.as_ref().map(|g| g.0)));
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(&p.x_label)
            .y_desc(&p.y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| {
                if *v >= 1.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v:.2}")
                }
            })
            .draw()
            .map_err(plot_err)?;
        if let Some((g, label)) = &p.guide {
            chart
                .draw_series(LineSeries::new(
                    [(x0, *g), (x1, *g)],
                    BLACK.mix(0.5).stroke_width(1),
                ))
                .map_err(plot_err)?
                .label(label.clone())
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.mix(0.5)));
        }
        for (i, s) in p.series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|q| q.0 > 0.0 && q.1 > 0.0 && q.0.is_finite() && q.1.is_finite())
                .collect();
            let width = if i == 0 { 3 } else { 2 };
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(width)))
                .map_err(plot_err)?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(3))
                });
            chart
                .draw_series(pts.iter().map(|&q| Circle::new(q, 3, colour.filled())))
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(plot_err)?;
    }
    Ok(())
}
