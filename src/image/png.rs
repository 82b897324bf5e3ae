//! 8-bit PNG output of display values, written atomically.

use crate::color::{encode_8bit, Encoding};
use crate::{Error, Result};
use std::path::Path;

/// Encode linear display values n ∈ [0, 1] to 8-bit codes `round(255 V)`.
pub fn encode_rgb8(display_linear: &[[f32; 3]], encoding: Encoding) -> Vec<u8> {
    display_linear
        .iter()
        .flat_map(|c| c.map(|v| encode_8bit(encoding, v)))
        .collect()
}

/// Write already-encoded 8-bit RGB bytes as a PNG, atomically.
pub fn write_rgb8_bytes(path: &Path, width: usize, height: usize, bytes: Vec<u8>) -> Result<()> {
    let img = image::RgbImage::from_raw(width as u32, height as u32, bytes).ok_or_else(|| {
        Error::image(
            path,
            format!("buffer does not hold {width}×{height} RGB pixels"),
        )
    })?;
    crate::io::write_atomic_with(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| Error::image(path, e.to_string()))
    })
}

/// Write linear display values as an 8-bit PNG with `encoding` (sRGB or gamma), atomically.
pub fn write_srgb8(
    path: &Path,
    width: usize,
    height: usize,
    display_linear: &[[f32; 3]],
    encoding: Encoding,
) -> Result<()> {
    if display_linear.len() != width * height {
        return Err(Error::image(
            path,
            format!(
                "{} pixels given for a {width}×{height} image",
                display_linear.len()
            ),
        ));
    }
    write_rgb8_bytes(path, width, height, encode_rgb8(display_linear, encoding))
}
