//! OpenEXR output and input of radiance images with tonemeter's metadata.
//!
//! # What [`write`] puts in the file
//! One single-part scan-line layer, ZIP16 compression, `LineOrder::Increasing` (so the
//! bytes do not depend on thread scheduling), all channels `f32` (f16 would overflow above
//! 65504 cd/m²):
//!
//! | channel | content |
//! |---|---|
//! | `R`, `G`, `B` | linear Rec.709, cd/m² per channel when absolute |
//! | `emitter` | fraction of samples whose first hit was self-emitting (if present) |
//! | `variance` | variance of the pixel's mean luminance estimate, (cd/m²)² (if present) |
//! | `variance.R`, `variance.G`, `variance.B` | variance of each channel's mean estimate, (cd/m²)² (if present) |
//!
//! Header attributes: the standard `whiteLuminance` = 1.0 for absolute images (cd/m² per
//! unit value), `software` = `tonemeter <version>`, and ONE custom text attribute
//! `tonemeter` holding JSON metadata ([`HeaderMetadata`]: units, spp, seed, scene, camera,
//! diffusor readings). Text attributes are stored as UTF-8 bytes.
//!
//! # What [`read`] accepts
//! Any flat (non-deep) RGB EXR: tonemeter's own files, Blender multi-layer files
//! (`ViewLayer.Combined.R`), Mitsuba, pbrt. Samples may be f16, f32 or u32. A luminance-only
//! `Y` image reads as grey. NaN and infinite pixels are kept as they are; callers that need
//! finite data check [`RadianceImage::first_invalid_pixel`]:
//!
//! ```no_run
//! # fn main() -> tonemeter::Result<()> {
//! let img = tonemeter::image::exr::read(std::path::Path::new("render.exr"))?;
//! if let Some(i) = img.first_invalid_pixel() {
//!     eprintln!("pixel ({}, {}) is NaN, infinite or negative", i % img.width, i / img.width);
//! }
//! # Ok(()) }
//! ```

use std::path::Path;

use exr::meta::attribute::{AttributeValue, Text};
use exr::meta::MetaData;
use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, ReadChannels,
    ReadLayers, SmallVec, WritableImage,
};

use super::{DiffusorReading, ImageMeta, RadianceImage, Units};
use crate::error::catch_panic;
use crate::{Error, Result};

/// Largest data window (width × height of one layer) [`read`] accepts. Checked on the header
/// before any pixel buffer is allocated.
pub const MAX_PIXELS: usize = 1 << 28;

/// Largest total number of samples (pixels × channels, summed over all layers) [`read`]
/// accepts: four channels of a [`MAX_PIXELS`] image. Guards files declaring many parts.
pub const MAX_SAMPLES: usize = 4 * MAX_PIXELS;

/// The one custom attribute (text): a JSON object [`HeaderMetadata`] with `units`
/// (`"cd/m^2"`, `"lux"` or `"relative"`), `spp`, `seed` (decimal string), `scene`, `camera` and
/// `diffusors` (the readings).
pub const ATTR_METADATA: &str = "tonemeter";

/// tonemeter's metadata as stored in the [`ATTR_METADATA`] attribute.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct HeaderMetadata {
    /// `"cd/m^2"`, `"lux"` or `"relative"`.
    pub units: String,
    /// Samples per pixel.
    #[serde(default)]
    pub spp: Option<u32>,
    /// Seed as a decimal string (JSON numbers lose u64 precision in many readers).
    #[serde(default)]
    pub seed: Option<String>,
    /// Scene file.
    #[serde(default)]
    pub scene: Option<String>,
    /// Camera name.
    #[serde(default)]
    pub camera: Option<String>,
    /// Diffusor readings.
    #[serde(default)]
    pub diffusors: Vec<DiffusorReading>,
}

/// Units value for absolute images.
pub const UNITS_ABSOLUTE: &str = "cd/m^2";
/// Units value for relative images.
pub const UNITS_RELATIVE: &str = "relative";
/// Units value for illuminance images.
pub const UNITS_LUX: &str = "lux";

/// Name of the emitter-fraction channel.
pub const CHANNEL_EMITTER: &str = "emitter";
/// Name of the luminance-variance channel.
pub const CHANNEL_VARIANCE: &str = "variance";
/// Names of the per-channel variance channels (R, G, B).
pub const CHANNELS_CHANNEL_VARIANCE: [&str; 3] = ["variance.R", "variance.G", "variance.B"];

fn text(s: &str) -> Text {
    // OpenEXR text attribute values are length-prefixed bytes; store UTF-8.
    Text::from_bytes_unchecked(SmallVec::from_slice(s.as_bytes()))
}

fn text_to_string(t: &Text) -> String {
    String::from_utf8_lossy(t.bytes()).into_owned()
}

/// Write `image` to `path` atomically (temporary sibling file, then rename).
///
/// Buffer lengths are checked first; an inconsistent image is an error and nothing is written.
pub fn write(path: &Path, image: &RadianceImage) -> Result<()> {
    let (w, h) = (image.width, image.height);
    let n = w
        .checked_mul(h)
        .ok_or_else(|| Error::image(path, "image size overflows"))?;
    if n == 0 {
        return Err(Error::image(
            path,
            format!("cannot write an empty {w}×{h} image"),
        ));
    }
    let check = |what: &str, len: usize| {
        if len == n {
            Ok(())
        } else {
            Err(Error::image(
                path,
                format!("{what} buffer has {len} values for a {w}×{h} image"),
            ))
        }
    };
    check("rgb", image.rgb.len())?;
    if let Some(e) = &image.emitter_fraction {
        check("emitter_fraction", e.len())?;
    }
    if let Some(v) = &image.variance {
        check("variance", v.len())?;
    }
    if let Some(v) = &image.channel_variance {
        check("channel_variance", v.len())?;
    }
    let plane = |c: usize| FlatSamples::F32(image.rgb.iter().map(|p| p[c]).collect());
    let mut channels = vec![
        AnyChannel::new("R", plane(0)),
        AnyChannel::new("G", plane(1)),
        AnyChannel::new("B", plane(2)),
    ];
    if let Some(e) = &image.emitter_fraction {
        channels.push(AnyChannel::new(
            CHANNEL_EMITTER,
            FlatSamples::F32(e.clone()),
        ));
    }
    if let Some(v) = &image.variance {
        channels.push(AnyChannel::new(
            CHANNEL_VARIANCE,
            FlatSamples::F32(v.clone()),
        ));
    }
    if let Some(v) = &image.channel_variance {
        for (c, name) in CHANNELS_CHANNEL_VARIANCE.iter().enumerate() {
            channels.push(AnyChannel::new(
                *name,
                FlatSamples::F32(v.iter().map(|p| p[c]).collect()),
            ));
        }
    }

    let meta = &image.meta;
    let mut attrs = LayerAttributes {
        software_name: Some(text(&format!("tonemeter {}", env!("CARGO_PKG_VERSION")))),
        ..Default::default()
    };
    let units = match meta.units {
        Units::AbsoluteCdM2 => {
            attrs.white_luminance = Some(1.0);
            UNITS_ABSOLUTE
        }
        Units::Relative => UNITS_RELATIVE,
        Units::IlluminanceLux => UNITS_LUX,
    };
    // All custom metadata goes into ONE attribute: the exr crate writes its attribute map in
    // HashMap order, which changes from run to run, so several custom attributes would make
    // the file's bytes differ between identical renders.
    let header = HeaderMetadata {
        units: units.to_string(),
        spp: meta.spp,
        seed: meta.seed.map(|s| s.to_string()),
        scene: meta.scene.clone(),
        camera: meta.camera.clone(),
        diffusors: meta.diffusors.clone(),
    };
    let json = serde_json::to_string(&header)
        .map_err(|e| Error::image(path, format!("cannot encode metadata: {e}")))?;
    attrs
        .other
        .insert(text(ATTR_METADATA), AttributeValue::Text(text(&json)));

    // ZIP16 scan lines with LineOrder::Increasing: byte-stable even with parallel compression.
    let layer = Layer::new(
        (w, h),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let exr_image = Image::from_layer(layer);
    crate::io::write_atomic_with(path, |tmp| {
        exr_image.write().to_file(tmp).map_err(|e| match e {
            exr::error::Error::Io(io) => Error::io(tmp, io),
            other => Error::image(path, format!("cannot write EXR: {other}")),
        })
    })
}

/// Run a call into the exr crate, turning a panic into an error.
///
/// Guards exr 1.74.3, which can panic instead of returning an error on some malformed
/// input (arithmetic on hostile header values, slice indexing while decompressing). The
/// pixel read runs with `non_parallel()`: exr's parallel decompressor spawns tasks on a
/// rayon pool without a panic handler, where a panic would abort the process rather than
/// unwind to this boundary.
fn guarded<T>(path: &Path, f: impl FnOnce() -> exr::error::Result<T>) -> Result<T> {
    match catch_panic(f, "the EXR decoder panicked") {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(exr::error::Error::Io(e))) => Err(Error::io(path, e)),
        Ok(Err(e)) => Err(Error::image(path, format!("malformed EXR: {e}"))),
        Err(msg) => Err(Error::image(path, format!("malformed EXR: {msg}"))),
    }
}

/// The channels chosen from a file: (layer index, R, G, B) or (layer index, Y).
enum Pick {
    Rgb { layer: usize, prefix: String },
    Grey { layer: usize, prefix: String },
}

/// Read an RGB (or luminance-only `Y`) EXR into a [`RadianceImage`].
///
/// The header is read and checked against [`MAX_PIXELS`] / [`MAX_SAMPLES`] before any
/// pixel data. Units: `tonemeter.units = cd/m^2` → absolute; otherwise a positive finite
/// `whiteLuminance` k → absolute with all values multiplied by k (variance by k²);
/// otherwise [`Units::Relative`].
pub fn read(path: &Path) -> Result<RadianceImage> {
    let meta = guarded(path, || MetaData::read_from_file(path, false))?;
    let mut total = 0usize;
    for h in meta.headers.iter() {
        let (w, hh) = (h.layer_size.width(), h.layer_size.height());
        let area = w.checked_mul(hh).filter(|&a| a <= MAX_PIXELS).ok_or_else(|| {
            Error::image(path, format!("data window {w}×{hh} exceeds the limit of {MAX_PIXELS} pixels (MAX_PIXELS)"))
        })?;
        total = total.saturating_add(area.saturating_mul(h.channels.list.len()));
    }
    if total > MAX_SAMPLES {
        return Err(Error::image(
            path,
            format!("the file declares {total} samples over all layers, more than the limit of {MAX_SAMPLES}"),
        ));
    }

    let img = guarded(path, || {
        exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .non_parallel()
            .from_file(path)
    })?;

    let layers = &img.layer_data;
    let name_of = |c: &AnyChannel<FlatSamples>| text_to_string(&c.name);
    let find = |layer: usize, name: &str| {
        layers[layer]
            .channel_data
            .list
            .iter()
            .find(|c| name_of(c) == name)
    };

    // Candidates: every (layer, prefix) with prefixR/G/B, prefix "" or ending in '.'.
    let mut best: Option<(u8, Pick)> = None;
    for (li, layer) in layers.iter().enumerate() {
        let lname = layer
            .attributes
            .layer_name
            .as_ref()
            .map(text_to_string)
            .unwrap_or_default();
        for c in layer.channel_data.list.iter() {
            let n = name_of(c);
            for (suffix, rgb) in [("R", true), ("Y", false)] {
                let Some(prefix) = n.strip_suffix(suffix) else {
                    continue;
                };
                if !(prefix.is_empty() || prefix.ends_with('.')) {
                    continue;
                }
                if rgb
                    && (find(li, &format!("{prefix}G")).is_none()
                        || find(li, &format!("{prefix}B")).is_none())
                {
                    continue;
                }
                let key = format!("{lname}.{prefix}").to_lowercase();
                let mut score = if key.contains("combined") || key.contains("rgba") {
                    0
                } else if prefix.is_empty() {
                    1
                } else {
                    2
                };
                if !rgb {
                    score += 10; // any RGB beats a grey Y
                }
                let pick = if rgb {
                    Pick::Rgb {
                        layer: li,
                        prefix: prefix.to_string(),
                    }
                } else {
                    Pick::Grey {
                        layer: li,
                        prefix: prefix.to_string(),
                    }
                };
                if best.as_ref().is_none_or(|(s, _)| score < *s) {
                    best = Some((score, pick));
                }
            }
        }
    }
    let Some((_, pick)) = best else {
        let mut found = Vec::new();
        for layer in layers.iter() {
            let lname = layer.attributes.layer_name.as_ref().map(text_to_string);
            for c in layer.channel_data.list.iter() {
                found.push(match &lname {
                    Some(l) => format!("{l}.{}", name_of(c)),
                    None => name_of(c),
                });
            }
        }
        return Err(Error::image(
            path,
            format!(
                "no RGB (R, G, B or *.R, *.G, *.B) or luminance (Y) channels; found: {}",
                found.join(", ")
            ),
        ));
    };

    let (li, prefix) = match &pick {
        Pick::Rgb { layer, prefix } | Pick::Grey { layer, prefix } => (*layer, prefix.clone()),
    };
    let layer = &layers[li];
    let (w, h) = (layer.size.width(), layer.size.height());
    let n = w * h;
    let plane = |name: &str| -> Result<Option<Vec<f32>>> {
        let Some(c) = find(li, name) else {
            return Ok(None);
        };
        if c.sample_data.len() != n {
            return Err(Error::image(
                path,
                format!("channel {name} is subsampled; not supported"),
            ));
        }
        Ok(Some(c.sample_data.values_as_f32().collect()))
    };
    let required = |name: &str| plane(name).map(|p| p.expect("chosen channel exists"));

    let mut rgb: Vec<[f32; 3]> = match pick {
        Pick::Rgb { .. } => {
            let (r, g, b) = (
                required(&format!("{prefix}R"))?,
                required(&format!("{prefix}G"))?,
                required(&format!("{prefix}B"))?,
            );
            (0..n).map(|i| [r[i], g[i], b[i]]).collect()
        }
        Pick::Grey { .. } => required(&format!("{prefix}Y"))?
            .into_iter()
            .map(|y| [y, y, y])
            .collect(),
    };
    let emitter_fraction = plane(&format!("{prefix}{CHANNEL_EMITTER}"))?;
    let mut variance = plane(&format!("{prefix}{CHANNEL_VARIANCE}"))?;
    let mut channel_variance =
        match CHANNELS_CHANNEL_VARIANCE.map(|name| plane(&format!("{prefix}{name}"))) {
            [Ok(Some(r)), Ok(Some(g)), Ok(Some(b))] => {
                Some((0..n).map(|i| [r[i], g[i], b[i]]).collect::<Vec<_>>())
            }
            [r, g, b] => {
                r?;
                g?;
                b?;
                None
            }
        };

    // Attributes: the layer's own, then image-level ones (the exr crate copies image-level
    // custom attributes into every layer; look at both to be safe).
    let attr = |name: &str| {
        let key = text(name);
        layer
            .attributes
            .other
            .get(&key)
            .or_else(|| img.attributes.other.get(&key))
    };
    let attr_text = |name: &str| match attr(name) {
        Some(AttributeValue::Text(t)) => Some(text_to_string(t)),
        _ => None,
    };

    let header: Option<HeaderMetadata> = match attr_text(ATTR_METADATA) {
        Some(j) => Some(serde_json::from_str(&j).map_err(|e| {
            Error::image(
                path,
                format!("the {ATTR_METADATA} attribute is not valid tonemeter metadata: {e}"),
            )
        })?),
        None => None,
    };
    let units = match header.as_ref().map(|h| h.units.as_str()) {
        Some(UNITS_ABSOLUTE) => Units::AbsoluteCdM2,
        Some(UNITS_RELATIVE) => Units::Relative,
        Some(UNITS_LUX) => Units::IlluminanceLux,
        Some(other) => {
            return Err(Error::image(
                path,
                format!("unknown units {other:?} in the {ATTR_METADATA} attribute"),
            ))
        }
        None => match layer.attributes.white_luminance {
            Some(k) if k.is_finite() && k > 0.0 => {
                if k != 1.0 {
                    for p in rgb.iter_mut() {
                        for v in p.iter_mut() {
                            *v *= k;
                        }
                    }
                    if let Some(var) = variance.as_mut() {
                        var.iter_mut().for_each(|v| *v *= k * k);
                    }
                    if let Some(var) = channel_variance.as_mut() {
                        var.iter_mut().flatten().for_each(|v| *v *= k * k);
                    }
                }
                Units::AbsoluteCdM2
            }
            _ => Units::Relative,
        },
    };
    let seed = match header.as_ref().and_then(|h| h.seed.as_deref()) {
        Some(s) => Some(s.trim().parse::<u64>().map_err(|_| {
            Error::image(path, format!("seed in {ATTR_METADATA} is not a u64: {s:?}"))
        })?),
        None => None,
    };
    let (spp, scene, camera, diffusors) = match header {
        Some(h) => (h.spp, h.scene, h.camera, h.diffusors),
        None => (None, None, None, Vec::new()),
    };

    Ok(RadianceImage {
        width: w,
        height: h,
        rgb,
        emitter_fraction,
        variance,
        channel_variance,
        meta: ImageMeta {
            units,
            spp,
            seed,
            scene,
            camera,
            diffusors,
        },
    })
}
