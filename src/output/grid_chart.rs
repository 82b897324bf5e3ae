//! A sensor grid's value chart, as lighting reports print one: the plane in its own
//! coordinates (u to the right, v up, metres from the rectangle's origin), each cell shaded
//! by its reading and labelled with it in lux where the cell is large enough, and isolux
//! contours (marching squares over the points) at round levels, labelled.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

use crate::render::SensorSetOutput;
use crate::Result;

/// Plot area of the larger side, pixels.
const PLOT_PX: f64 = 720.0;

/// Round contour levels strictly between `lo` and `hi`: multiples of the 1-2-5 step that
/// gives at most about eight.
pub fn contour_levels(lo: f64, hi: f64) -> Vec<f64> {
    if !(hi > lo) {
        return Vec::new();
    }
    let raw = (hi - lo) / 8.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut out = Vec::new();
    let mut v = (lo / step).floor() * step + step;
    while v < hi {
        if v > lo {
            out.push(v);
        }
        v += step;
    }
    out
}

/// The segments where the field `e` (row-major, `nu` per row, points at `at(i, j)`) crosses
/// `level`, by marching squares over each square of four neighbouring points (a saddle is
/// joined one fixed way).
pub fn contour_segments(
    e: &[f64],
    nu: usize,
    level: f64,
    at: impl Fn(usize, usize) -> (f64, f64),
) -> Vec<[(f64, f64); 2]> {
    let nv = e.len() / nu.max(1);
    let mut out = Vec::new();
    for j in 0..nv.saturating_sub(1) {
        for i in 0..nu.saturating_sub(1) {
            // Corners counter-clockwise from (i, j); edges between consecutive corners.
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let val = |k: usize| e[c[k].1 * nu + c[k].0];
            let mut hits = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (val(k), val((k + 1) % 4));
                if (a < level) != (b < level) {
                    let t = (level - a) / (b - a);
                    let (pa, pb) = (at(c[k].0, c[k].1), at(c[(k + 1) % 4].0, c[(k + 1) % 4].1));
                    hits.push((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)));
                }
            }
            match hits[..] {
                [p, q] => out.push([p, q]),
                [p, q, r, s] => {
                    out.push([p, q]);
                    out.push([r, s]);
                }
                _ => {}
            }
        }
    }
    out
}

/// A reading as a chart prints it: three significant figures or so.
fn label(e: f64) -> String {
    if e >= 100.0 {
        format!("{e:.0}")
    } else if e >= 10.0 {
        format!("{e:.1}")
    } else {
        format!("{e:.2}")
    }
}

/// Render the chart of `set` (a grid) to RGB bytes; its width and height.
pub fn render(set: &SensorSetOutput) -> Result<(Vec<u8>, u32, u32)> {
    let Some(g) = &set.grid else {
        return Err(crate::Error::Config(format!(
            "'{}' is a point file, not a grid: it has no value chart",
            set.name
        )));
    };
    super::register_font();
    let [su, sv] = g.size_m.map(f64::from);
    let px_per_m = PLOT_PX / su.max(sv);
    let (left, bottom, top, right) = (70u32, 50u32, 40u32, 20u32);
    let w = (su * px_per_m).round() as u32 + left + right;
    let h = (sv * px_per_m).round() as u32 + top + bottom;
    let e: Vec<f64> = set.readings.iter().map(|r| r.illuminance_lux).collect();
    let lo = e.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = e.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let [du, dv] = g.step_m.map(f64::from);
    let nu = g.counts[0] as usize;
    let centre = |k: usize| {
        let [a, b] = g.plane_coords(k);
        (a as f64, b as f64)
    };
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("grid '{}': illuminance, lux", set.name),
                ("sans-serif", 18),
            )
            .margin_right(right)
            .x_label_area_size(bottom - 10)
            .y_label_area_size(left - 10)
            .build_cartesian_2d(0f64..su, 0f64..sv)
            .map_err(super::plot_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("u (m)")
            .y_desc("v (m)")
            .draw()
            .map_err(super::plot_err)?;
        // Brighter cells read more: white at the maximum, a mid grey at the minimum.
        let shade = |v: f64| {
            let t = if hi > lo { (v - lo) / (hi - lo) } else { 1.0 };
            let c = (150.0 + 105.0 * t).round() as u8;
            RGBColor(c, c, c)
        };
        chart
            .draw_series(e.iter().enumerate().map(|(k, &v)| {
                let (a, b) = centre(k);
                Rectangle::new(
                    [(a - du / 2.0, b - dv / 2.0), (a + du / 2.0, b + dv / 2.0)],
                    shade(v).filled(),
                )
            }))
            .map_err(super::plot_err)?;
        let cell_px = (du * px_per_m, dv * px_per_m);
        if cell_px.0 >= 30.0 && cell_px.1 >= 14.0 {
            let size = (cell_px.1 * 0.45).clamp(9.0, 14.0);
            let style = TextStyle::from(("sans-serif", size).into_font())
                .pos(Pos::new(HPos::Center, VPos::Center));
            chart
                .draw_series(
                    e.iter()
                        .enumerate()
                        .map(|(k, &v)| Text::new(label(v), centre(k), style.clone())),
                )
                .map_err(super::plot_err)?;
        }
        let at = |i: usize, j: usize| centre(j * nu + i);
        let red = RGBColor(200, 30, 30);
        for level in contour_levels(lo, hi) {
            let segs = contour_segments(&e, nu, level, at);
            chart
                .draw_series(
                    segs.iter()
                        .map(|s| PathElement::new(s.to_vec(), red.stroke_width(2))),
                )
                .map_err(super::plot_err)?;
            // The label at the segment nearest the plane's centre.
            if let Some(s) = segs.iter().min_by(|a, b| {
                let d =
                    |s: &[(f64, f64); 2]| (s[0].0 - su / 2.0).powi(2) + (s[0].1 - sv / 2.0).powi(2);
                d(a).total_cmp(&d(b))
            }) {
                let style = TextStyle::from(("sans-serif", 12).into_font()).color(&red);
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{} lux", label(level)),
                        s[0],
                        style,
                    )))
                    .map_err(super::plot_err)?;
            }
        }
        root.present().map_err(super::plot_err)?;
    }
    Ok((buf, w, h))
}

/// Render and write the chart as a PNG.
pub fn write(path: &Path, set: &SensorSetOutput) -> Result<()> {
    let (bytes, w, h) = render(set)?;
    crate::image::png::write_rgb8_bytes(path, w as usize, h as usize, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_levels() {
        assert_eq!(
            contour_levels(110.0, 456.0),
            vec![150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 450.0]
        );
        assert_eq!(contour_levels(0.0, 10.0), vec![2.0, 4.0, 6.0, 8.0]);
        assert!(contour_levels(5.0, 5.0).is_empty());
    }

    /// A linear field e = u crosses level 1.5 on the vertical line u = 1.5 of every row of
    /// squares.
    #[test]
    fn contour_of_a_ramp() {
        let e = [0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0, 3.0];
        let segs = contour_segments(&e, 4, 1.5, |i, j| (i as f64, j as f64));
        assert_eq!(segs.len(), 2);
        for s in segs {
            assert!(s.iter().all(|p| (p.0 - 1.5).abs() < 1e-12), "{s:?}");
        }
    }
}
