//! Contact sheet: every tile side by side in a grid, each labelled (like the survey's colour plates).

use crate::color::{encode_8bit, Encoding};
use crate::Result;
use plotters::prelude::*;
use std::path::Path;

/// One labelled tile: linear display values.
pub struct Tile<'a> {
    /// Label (operator name and key parameter).
    pub label: String,
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Linear display values n ∈ [0, 1].
    pub display_linear: &'a [[f32; 3]],
}

/// Render the sheet to 8-bit RGB bytes: `columns` tiles per row, each scaled (nearest) to
/// at most `tile_width` pixels wide, with a label strip above. Returns (width, height, bytes).
pub fn render(
    tiles: &[Tile],
    columns: usize,
    tile_width: usize,
    encoding: Encoding,
) -> Result<(usize, usize, Vec<u8>)> {
    super::register_font();
    let columns = columns.max(1).min(tiles.len().max(1));
    let (tw0, th0) = tiles.first().map(|t| (t.width, t.height)).unwrap_or((1, 1));
    let tw = tile_width.max(1); // nearest-neighbour scaling up or down
    let th = (th0 * tw / tw0.max(1)).max(1);
    // Labels ("name  key=value unit") go on two lines, the font scaled to the tile, so narrow
    // tiles do not overlap their neighbours' labels.
    let font_px = (tw as f64 / 16.0).clamp(9.0, 14.0);
    let line_h = (font_px * 1.25).ceil() as usize;
    let label_h = 2 * line_h + 4;
    let rows = tiles.len().div_ceil(columns);
    let (w, h) = (columns * tw, rows * (th + label_h));
    let mut buf = vec![255u8; w * h * 3];
    for (i, t) in tiles.iter().enumerate() {
        let (ox, oy) = ((i % columns) * tw, (i / columns) * (th + label_h) + label_h);
        for y in 0..th {
            let sy = (y * t.height / th).min(t.height - 1);
            for x in 0..tw {
                let sx = (x * t.width / tw).min(t.width - 1);
                let c = t.display_linear[sy * t.width + sx];
                let o = ((oy + y) * w + ox + x) * 3;
                for k in 0..3 {
                    buf[o + k] = encode_8bit(encoding, c[k]);
                }
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
        for (i, t) in tiles.iter().enumerate() {
            let (ox, oy) = ((i % columns) * tw, (i / columns) * (th + label_h));
            let (first, second) = match t.label.split_once("  ") {
                Some((a, b)) => (a.trim(), b.trim()),
                None => (t.label.as_str(), ""),
            };
            for (k, line) in [first, second].into_iter().enumerate() {
                root.draw(&Text::new(
                    line.to_string(),
                    (ox as i32 + 3, (oy + 2 + k * line_h) as i32),
                    ("sans-serif", font_px).into_font().color(&BLACK),
                ))
                .map_err(super::plot_err)?;
            }
        }
        root.present().map_err(super::plot_err)?;
    }
    Ok((w, h, buf))
}

/// Render and write the sheet as a PNG (atomically).
pub fn write(
    path: &Path,
    tiles: &[Tile],
    columns: usize,
    tile_width: usize,
    encoding: Encoding,
) -> Result<()> {
    let (w, h, bytes) = render(tiles, columns, tile_width, encoding)?;
    crate::image::png::write_rgb8_bytes(path, w, h, bytes)
}
