//! A shard's sums as an OpenEXR file: layer `pixels` (the image's size) and, when the
//! render has diffusors or sensor points, layer `diffusors` (one pixel per element, in the
//! render's order, height 1). Each layer has the [`ELEMENT_WORDS`] channels of
//! [`word_names`], all `u32`: the exact fixed-point sums, 32 bits a channel. RLE
//! compression, increasing line order (the bytes depend only on the sums).
//!
//! [`add_from_bytes`] adds a file's sums into running totals, block by block, so merging any
//! number of shards holds one set of totals, one file's bytes and one decoded block at a time.

use std::path::Path;

use exr::block::reader::ChunksReader;
use exr::math::Vec2;
use exr::meta::attribute::SampleType;
use exr::meta::attribute::Text;
use exr::meta::header::Header;
use exr::meta::BlockDescription;
use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec,
    WritableImage,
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
        // RLE: the sums' high words are runs of zeros and their low words noise that no
        // compressor shrinks, so ZIP would cost time for nothing.
        Encoding {
            compression: exr::prelude::Compression::RLE,
            blocks: exr::prelude::Blocks::ScanLines,
            line_order: exr::prelude::LineOrder::Increasing,
        },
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

/// Where one layer of a shard file goes in the totals, and which of its lines were added.
struct LayerPlan {
    diffusors: bool,
    width: usize,
    /// Bytes of one decoded line (every channel's samples of that line, one after another).
    line_bytes: usize,
    /// Byte offset, within a decoded line, of each word's samples (the order of [`word_names`]).
    word_offsets: [usize; ELEMENT_WORDS],
    /// One line's elements as words, reused from line to line.
    line_words: Vec<[u32; ELEMENT_WORDS]>,
    lines_added: Vec<bool>,
}

impl LayerPlan {
    fn new(path: &Path, header: &Header, total: &PartialSums) -> Result<LayerPlan> {
        let lname = header
            .own_attributes
            .layer_name
            .as_ref()
            .map(|t| t.to_string());
        let (diffusors, elements) = match lname.as_deref() {
            Some(LAYER_PIXELS) => (false, total.pixels.len()),
            Some(LAYER_DIFFUSORS) => (true, total.diffusors.len()),
            other => {
                return Err(Error::image(
                    path,
                    format!("unexpected layer {other:?} in a shard file"),
                ))
            }
        };
        let (width, height) = (header.layer_size.width(), header.layer_size.height());
        if width * height != elements {
            return Err(Error::image(
                path,
                format!(
                    "layer '{}' has {} elements, the render has {elements}",
                    lname.unwrap_or_default(),
                    width * height
                ),
            ));
        }
        if header.deep || !matches!(header.blocks, BlockDescription::ScanLines) {
            return Err(Error::image(path, "not a shard file: not flat scan lines"));
        }
        // A line holds each channel's samples in turn, channels in the file's order.
        let mut offsets = Vec::with_capacity(header.channels.list.len());
        let mut line_bytes = 0;
        for c in &header.channels.list {
            if c.sampling != Vec2(1, 1) {
                return Err(Error::image(
                    path,
                    format!("channel '{}' of a shard file is subsampled", c.name),
                ));
            }
            offsets.push(line_bytes);
            line_bytes += width * c.sample_type.bytes_per_sample();
        }
        let mut word_offsets = [0; ELEMENT_WORDS];
        for (offset, n) in word_offsets.iter_mut().zip(word_names()) {
            let (i, c) = header
                .channels
                .list
                .iter()
                .enumerate()
                .find(|(_, c)| c.name.to_string() == n)
                .ok_or_else(|| Error::image(path, format!("shard file without channel '{n}'")))?;
            if c.sample_type != SampleType::U32 {
                return Err(Error::image(
                    path,
                    format!("channel '{n}' of a shard file is not u32"),
                ));
            }
            *offset = offsets[i];
        }
        Ok(LayerPlan {
            diffusors,
            width,
            line_bytes,
            word_offsets,
            line_words: vec![[0; ELEMENT_WORDS]; width],
            lines_added: vec![false; height],
        })
    }

    /// Add the decoded lines `data`, the first of them line `y0`, to `target`.
    fn add(
        &mut self,
        path: &Path,
        y0: usize,
        data: &[u8],
        target: &mut [ElementSums],
    ) -> Result<()> {
        let bad = |what: &str| Error::image(path, format!("not a readable shard file: {what}"));
        if self.line_bytes == 0 || data.len() % self.line_bytes != 0 {
            return Err(bad("a block of partial lines"));
        }
        for (y, line) in (y0..).zip(data.chunks_exact(self.line_bytes)) {
            match self.lines_added.get_mut(y) {
                Some(added @ false) => *added = true,
                _ => return Err(bad(&format!("line {y} stored twice or out of range"))),
            }
            // Gather each element's words plane by plane (sequential reads), then add them
            // element by element.
            for (k, &offset) in self.word_offsets.iter().enumerate() {
                let plane = &line[offset..offset + 4 * self.width];
                for (words, sample) in self.line_words.iter_mut().zip(plane.chunks_exact(4)) {
                    words[k] = u32::from_ne_bytes(sample.try_into().expect("4 bytes"));
                }
            }
            let row = &mut target[y * self.width..(y + 1) * self.width];
            for (t, words) in row.iter_mut().zip(&self.line_words) {
                t.merge(&ElementSums::from_words(words));
            }
        }
        Ok(())
    }
}

/// Add the sums in `bytes`, the contents of the shard file `path`, to `total` (whose image
/// size and element count the file must have). The file is decoded one block of lines at a
/// time, each added as it comes: memory beyond `bytes` is one block, not the file's channels.
pub fn add_from_bytes(path: &Path, bytes: &[u8], total: &mut PartialSums) -> Result<()> {
    let exr_error = |e: exr::error::Error| match e {
        exr::error::Error::Io(io) => Error::io(path, io),
        other => Error::image(path, format!("not a readable shard file: {other}")),
    };
    let reader = exr::block::read(std::io::Cursor::new(bytes), false).map_err(exr_error)?;
    let mut plans = reader
        .headers()
        .iter()
        .map(|h| LayerPlan::new(path, h, total))
        .collect::<Result<Vec<_>>>()?;
    let mut blocks = reader
        .all_chunks(false)
        .map_err(exr_error)?
        .sequential_decompressor(false);
    while let Some(block) = blocks.decompress_next_block() {
        let block = block.map_err(exr_error)?;
        let plan = &mut plans[block.index.layer];
        let target = if plan.diffusors {
            &mut total.diffusors
        } else {
            &mut total.pixels
        };
        let y0 = block.index.pixel_position.y();
        plan.add(path, y0, &block.data, target)?;
    }
    for p in &plans {
        if let Some(y) = p.lines_added.iter().position(|added| !added) {
            return Err(Error::image(
                path,
                format!("not a readable shard file: line {y} missing"),
            ));
        }
    }
    if !plans.iter().any(|p| p.diffusors) && !total.diffusors.is_empty() {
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
