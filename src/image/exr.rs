//! OpenEXR output and input of radiance images with tonemeter's metadata.
//!
//! TEMP STUB: a minimal reader so `tonemeter tonemap` runs on this branch; the merge takes
//! the real implementation (another engineer's `src/image/exr.rs`).

use crate::image::{RadianceImage, Units};
use crate::Result;
use std::path::Path;

/// Read the first RGB(A) layer of an EXR. `Units::AbsoluteCdM2` if the header has a
/// `units` text attribute naming cd/m² or a `whiteLuminance` of 1; `Relative` otherwise.
pub fn read(path: &Path) -> Result<RadianceImage> {
    // TEMP STUB
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res: Vec2<usize>, _: &RgbaChannels| {
            (res.width(), vec![[0.0f32; 3]; res.width() * res.height()])
        },
        |(w, px): &mut (usize, Vec<[f32; 3]>),
         pos: Vec2<usize>,
         (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| crate::Error::image(path, e.to_string()))?;
    let attrs = &img.layer_data.attributes;
    let size = img.layer_data.size;
    let absolute = attrs.other.iter().any(|(k, v)| {
        k.to_string() == "units" && matches!(v, AttributeValue::Text(t) if t.to_string().replace('²', "2").contains("cd/m2"))
    }) || attrs.white_luminance == Some(1.0);
    let mut out = RadianceImage::new(size.width(), size.height());
    out.rgb = img.layer_data.channel_data.pixels.1;
    out.meta.units = if absolute {
        Units::AbsoluteCdM2
    } else {
        Units::Relative
    };
    Ok(out)
}
