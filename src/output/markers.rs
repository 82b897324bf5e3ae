//! The diffusor overlay: the preview image with each diffusor drawn as a marker with its
//! name and reading in lux, so a user placing probes sees where they are.

use crate::color::{encode_8bit, Encoding};
use crate::Result;
use plotters::prelude::*;
use std::path::Path;

/// A marker: image position in pixels (None = behind the camera) and its label.
pub struct Marker {
    /// Pixel position (x right, y down).
    pub pixel: Option<(f32, f32)>,
    /// Text next to the marker.
    pub label: String,
}

/// Render the overlay to 8-bit RGB bytes.
pub fn render(
    width: usize,
    height: usize,
    display_linear: &[[f32; 3]],
    markers: &[Marker],
    encoding: Encoding,
) -> Result<Vec<u8>> {
    super::register_font();
    let mut buf: Vec<u8> = display_linear
        .iter()
        .flat_map(|c| c.map(|v| encode_8bit(encoding, v)))
        .collect();
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (width as u32, height as u32)).into_drawing_area();
        let size = (height as f64 / 40.0).clamp(10.0, 16.0);
        let font = ("sans-serif", size).into_font();
        for m in markers {
            let Some((x, y)) = m.pixel else { continue };
            if !(x >= 0.0 && y >= 0.0 && x < width as f32 && y < height as f32) {
                continue;
            }
            let (x, y) = (x as i32, y as i32);
            let r = 5;
            // A black-and-yellow ring reads on both bright and dark backgrounds.
            root.draw(&Circle::new((x, y), r + 1, BLACK.stroke_width(3)))
                .map_err(super::plot_err)?;
            root.draw(&Circle::new((x, y), r, YELLOW.stroke_width(1)))
                .map_err(super::plot_err)?;
            root.draw(&PathElement::new(vec![(x - 2, y), (x + 2, y)], YELLOW))
                .map_err(super::plot_err)?;
            // Labels that would run off the right edge go to the left of the marker
            // (DejaVu Sans averages ~0.55 em per character).
            let text_w = (0.55 * size * m.label.chars().count() as f64) as i32;
            let tx = if x + r + 4 + text_w > width as i32 {
                (x - r - 4 - text_w).max(0)
            } else {
                x + r + 4
            };
            let ty = y - 7;
            root.draw(&Text::new(
                m.label.clone(),
                (tx + 1, ty + 1),
                font.clone().color(&BLACK),
            ))
            .map_err(super::plot_err)?;
            root.draw(&Text::new(
                m.label.clone(),
                (tx, ty),
                font.clone().color(&YELLOW),
            ))
            .map_err(super::plot_err)?;
        }
        root.present().map_err(super::plot_err)?;
    }
    Ok(buf)
}

/// Render and write the overlay as a PNG, atomically.
pub fn write(
    path: &Path,
    width: usize,
    height: usize,
    display_linear: &[[f32; 3]],
    markers: &[Marker],
    encoding: Encoding,
) -> Result<()> {
    let bytes = render(width, height, display_linear, markers, encoding)?;
    crate::image::png::write_rgb8_bytes(path, width, height, bytes)
}
