//! A shard's sums as an OpenEXR file: layer `pixels` (the image's size) and, when the
//! render has diffusors or sensor points, layer `diffusors` (one pixel per element, in the
//! render's order, height 1). Each layer has the [`ELEMENT_WORDS`] channels of
//! [`word_names`], all `u32`: the exact fixed-point sums, 32 bits a channel. ZIP16
//! compression, increasing line order (the bytes depend only on the sums).
//!
//! [`add_from_bytes`] adds a file's sums into running totals, so merging any number of
//! shards holds one set of totals and one file's channels at a time.

use std::path::Path;

use exr::meta::attribute::Text;
use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, ReadChannels,
    ReadLayers, SmallVec, WritableImage,
};

use crate::render::shard::{word_names, ElementSums, PartialSums, ELEMENT_WORDS};
use crate::{Error, Result};

/// The name of the pixels' layer.
pub const LAYER_PIXELS: &str = "pixels";
/// The name of the diffusors' layer.
pub const LAYER_DIFFUSORS: &str = "diffusors";

fn layer(
    name: &str,
    (w, h): (usize, usize),
    sums: &[ElementSums],
) -> Layer<AnyChannels<FlatSamples>> {
    let mut planes = vec![Vec::with_capacity(sums.len()); ELEMENT_WORDS];
    for s in sums {
        for (plane, word) in planes.iter_mut().zip(s.words()) {
            plane.push(word);
        }
    }
    let channels: Vec<AnyChannel<FlatSamples>> = word_names()
        .iter()
        .zip(planes)
        .map(|(n, p)| AnyChannel::new(n.as_str(), FlatSamples::U32(p)))
        .collect();
    let attrs = LayerAttributes {
        layer_name: Some(Text::from(name)),
        software_name: Some(Text::from(
            format!("tonemeter {}", env!("CARGO_PKG_VERSION")).as_str(),
        )),
        ..Default::default()
    };
    Layer::new(
        (w, h),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    )
}

/// Write `sums` to `path` (the caller stages it).
pub fn write(path: &Path, sums: &PartialSums) -> Result<()> {
    let size = (sums.width as usize, sums.height as usize);
    let mut layers = SmallVec::new();
    layers.push(layer(LAYER_PIXELS, size, &sums.pixels));
    if !sums.diffusors.is_empty() {
        let n = sums.diffusors.len();
        layers.push(layer(LAYER_DIFFUSORS, (n, 1), &sums.diffusors));
    }
    Image::from_layers(exr::meta::header::ImageAttributes::with_size(size), layers)
        .write()
        .to_file(path)
        .map_err(|e| match e {
            exr::error::Error::Io(io) => Error::io(path, io),
            other => Error::image(path, format!("cannot write the shard's sums: {other}")),
        })
}

/// Add the sums in `bytes`, the contents of the shard file `path`, to `total` (whose image
/// size and element count the file must have).
pub fn add_from_bytes(path: &Path, bytes: &[u8], total: &mut PartialSums) -> Result<()> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| match e {
            exr::error::Error::Io(io) => Error::io(path, io),
            other => Error::image(path, format!("not a readable shard file: {other}")),
        })?;
    let names = word_names();
    let mut seen_diffusors = false;
    for l in image.layer_data.iter() {
        let lname = l.attributes.layer_name.as_ref().map(|t| t.to_string());
        let target = match lname.as_deref() {
            Some(LAYER_PIXELS) => &mut total.pixels,
            Some(LAYER_DIFFUSORS) => {
                seen_diffusors = true;
                &mut total.diffusors
            }
            other => {
                return Err(Error::image(
                    path,
                    format!("unexpected layer {other:?} in a shard file"),
                ))
            }
        };
        let area = l.size.width() * l.size.height();
        if area != target.len() {
            return Err(Error::image(
                path,
                format!(
                    "layer '{}' has {area} elements, the render has {}",
                    lname.unwrap_or_default(),
                    target.len()
                ),
            ));
        }
        // Channels are sorted by name in the file: find each word's plane by name.
        let mut planes: Vec<&[u32]> = Vec::with_capacity(ELEMENT_WORDS);
        for n in &names {
            let c = l
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == *n)
                .ok_or_else(|| Error::image(path, format!("shard file without channel '{n}'")))?;
            match &c.sample_data {
                FlatSamples::U32(v) => planes.push(v),
                _ => {
                    return Err(Error::image(
                        path,
                        format!("channel '{n}' of a shard file is not u32"),
                    ))
                }
            }
        }
        let mut words = [0u32; ELEMENT_WORDS];
        for (i, t) in target.iter_mut().enumerate() {
            for (w, p) in words.iter_mut().zip(&planes) {
                *w = p[i];
            }
            t.merge(&ElementSums::from_words(&words));
        }
    }
    if !seen_diffusors && !total.diffusors.is_empty() {
        return Err(Error::image(
            path,
            format!(
                "the shard file has no diffusor sums, the render has {} diffusors and sensor points",
                total.diffusors.len()
            ),
        ));
    }
    Ok(())
}
