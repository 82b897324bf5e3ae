//! The log-luminance histogram (the survey's figure 1) with the min-info-loss interval,
//! the mean, the log average and the luminance of a white diffusor under the median
//! diffusor illuminance (E/π) marked.

use crate::tonemap::ImageStats;
use crate::Result;
use plotters::prelude::*;
use std::path::Path;

/// Marks on the histogram, cd/m² (None: not drawn).
#[derive(Debug, Clone, Default)]
pub struct Marks {
    /// Min-info-loss interval [A, B].
    pub min_info_loss: Option<(f64, f64)>,
}

/// Render the histogram of pixel luminance (log2 axis) to RGB bytes of `w`×`h`.
pub fn render(stats: &ImageStats, marks: &Marks, w: u32, h: u32) -> Result<Vec<u8>> {
    super::register_font();
    let hist = &stats.histogram;
    // Coarsen to 1/8 octave per bar; skip bin 0 (zeros and values ≤ lo).
    let group = ((0.125 / hist.bin_width).round() as usize).max(1);
    let bars: Vec<(f64, u64)> = hist.luminance[1..]
        .chunks(group)
        .enumerate()
        .map(|(i, c)| {
            (
                (hist.log2_lo + (1 + i * group) as f64 * hist.bin_width),
                c.iter().sum(),
            )
        })
        .collect();
    let first = bars.iter().position(|b| b.1 > 0).unwrap_or(0);
    let last = bars
        .iter()
        .rposition(|b| b.1 > 0)
        .unwrap_or(bars.len().saturating_sub(1));
    let (x0, x1) = (bars[first].0 - 1.0, bars[last].0 + 1.0);
    let ymax = bars.iter().map(|b| b.1).max().unwrap_or(1).max(1) as f64 * 1.1;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(super::plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Log-luminance histogram", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0f64..ymax)
            .map_err(super::plot_err)?;
        chart
            .configure_mesh()
            .x_desc("log2 luminance Y (cd/m²)")
            .y_desc(format!(
                "pixels per 1/{} octave",
                (1.0 / (group as f64 * hist.bin_width)).round()
            ))
            .draw()
            .map_err(super::plot_err)?;
        let step = group as f64 * hist.bin_width;
        chart
            .draw_series(bars[first..=last].iter().map(|&(x, n)| {
                Rectangle::new([(x, 0.0), (x + step, n as f64)], BLUE.mix(0.6).filled())
            }))
            .map_err(super::plot_err)?;
        if let Some((a, b)) = marks.min_info_loss {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a.log2(), 0.0), (b.log2(), ymax)],
                    RGBColor(255, 200, 0).mix(0.25).filled(),
                )))
                .map_err(super::plot_err)?
                .label(format!("min-info-loss [A, B] = [{a:.3}, {b:.3}] cd/m²"))
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 5), (x + 15, y + 5)],
                        RGBColor(255, 200, 0).filled(),
                    )
                });
        }
        let mut vline = |v: f64, color: RGBColor, label: String| -> Result<()> {
            if v > 0.0 {
                let x = v.log2();
                chart
                    .draw_series(LineSeries::new(
                        vec![(x, 0.0), (x, ymax)],
                        color.stroke_width(2),
                    ))
                    .map_err(super::plot_err)?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 15, y)], color.stroke_width(2))
                    });
            }
            Ok(())
        };
        vline(
            stats.mean_luminance,
            RED,
            format!("arithmetic mean {:.4} cd/m²", stats.mean_luminance),
        )?;
        vline(
            stats.log_average,
            GREEN,
            format!("log average {:.4} cd/m²", stats.log_average),
        )?;
        if let Some(e) = stats.median_diffusor_lux {
            let l = e / std::f64::consts::PI;
            vline(
                l,
                MAGENTA,
                format!("white diffusor under median E = {e:.4} lux: E/π = {l:.4} cd/m²"),
            )?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(super::plot_err)?;
        root.present().map_err(super::plot_err)?;
    }
    Ok(buf)
}

/// The histogram as the commands write it (900 × 500 px), marking min-info-loss's interval
/// [A, B] in cd/m² if it is known.
pub fn write_standard(
    path: &Path,
    stats: &ImageStats,
    min_info_loss: Option<(f64, f64)>,
) -> Result<()> {
    write(path, stats, &Marks { min_info_loss }, 900, 500)
}

/// Render and write the histogram PNG (atomically).
pub fn write(path: &Path, stats: &ImageStats, marks: &Marks, w: u32, h: u32) -> Result<()> {
    let bytes = render(stats, marks, w, h)?;
    crate::image::png::write_rgb8_bytes(path, w as usize, h as usize, bytes)
}
