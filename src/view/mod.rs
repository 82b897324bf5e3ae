//! Interactive calibration (survey §2.2) as data: the parameter set a person chooses in
//! `tonemeter view`, saved as JSON and read back by `tonemeter tonemap --params`, plus a
//! [`Session`] that keeps an image and its statistics so each new parameter set maps
//! without recomputing them. No HTTP here: the server lives in the CLI.

use crate::color::encode_8bit;
use crate::image::RadianceImage;
use crate::tonemap::{self, ColourMode, Display, Encoding, ImageStats, Mapped, Params};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Aperture range accepted, log2 steps (the survey's bracket is ±3).
pub const APERTURE_RANGE: (f64, f64) = (-10.0, 10.0);
/// Contrast range accepted (operator contrast and display contrast), exclusive of 1.
pub const CONTRAST_MAX: f64 = 1e6;
/// Display maximum luminance range accepted, cd/m².
pub const DISPLAY_MAX_RANGE_CD_M2: (f64, f64) = (1e-3, 1e5);
/// Schlick M range accepted (darkest visible level).
pub const SCHLICK_M_RANGE: (f64, f64) = (1e-3, 1e4);
/// Atmosphere factor range accepted.
pub const ATMOSPHERE_RANGE: (f64, f64) = (1e-3, 1e3);

fn default_op() -> String {
    "interactive".into()
}
fn default_display_max() -> f64 {
    100.0
}
fn default_display_contrast() -> f64 {
    50.0
}
fn default_encoding() -> String {
    "srgb".into()
}
fn default_gamma() -> f64 {
    2.2
}

/// One operator with its parameters and the display: everything that decides the PNG.
/// `None` fields take the operator's defaults (docs/operators.md). Unknown keys are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewParams {
    /// Operator name (one of [`tonemap::ALL_OPERATOR_NAMES`]).
    #[serde(default = "default_op")]
    pub op: String,
    /// Colour mode `scale` | `ratio` | `channel` (None: the operator's own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_mode: Option<String>,
    /// Interactive: aperture a, log2 steps (+1 darkens).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aperture: Option<f64>,
    /// Interactive / min-info-loss: contrast c (None: the display contrast).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contrast: Option<f64>,
    /// Interactive: exponent x of the non-linear form, (0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponent: Option<f64>,
    /// Incident: atmosphere factor c_atm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atmosphere: Option<f64>,
    /// Schlick: darkest visible level M.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m: Option<f64>,
    /// Display maximum luminance, cd/m².
    #[serde(default = "default_display_max")]
    pub display_max_cd_m2: f64,
    /// Display contrast.
    #[serde(default = "default_display_contrast")]
    pub display_contrast: f64,
    /// Encoding `srgb` | `gamma`.
    #[serde(default = "default_encoding")]
    pub encoding: String,
    /// Gamma of the `gamma` encoding.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// The EXR these parameters were chosen for (file name; informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

impl Default for ViewParams {
    fn default() -> Self {
        ViewParams {
            op: default_op(),
            colour_mode: None,
            aperture: None,
            contrast: None,
            exponent: None,
            atmosphere: None,
            m: None,
            display_max_cd_m2: default_display_max(),
            display_contrast: default_display_contrast(),
            encoding: default_encoding(),
            gamma: default_gamma(),
            source: None,
        }
    }
}

fn in_range(what: &str, unit: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "{what} must be in [{lo}, {hi}]{unit}, got {v}"
        )))
    }
}

fn contrast_ok(what: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 1.0 && v <= CONTRAST_MAX {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "{what} must be in (1, {CONTRAST_MAX}], got {v}"
        )))
    }
}

impl ViewParams {
    /// Parse from JSON text; `origin` names the source in errors (a file path, "request").
    pub fn from_json(text: &str, origin: &str) -> Result<Self> {
        let p: ViewParams = serde_json::from_str(text)
            .map_err(|e| Error::Config(format!("{origin}: bad parameters: {e}")))?;
        p.validate()
            .map_err(|e| Error::Config(format!("{origin}: {e}")))?;
        Ok(p)
    }

    /// Check the operator name and every parameter's range.
    pub fn validate(&self) -> Result<()> {
        if !tonemap::ALL_OPERATOR_NAMES.contains(&self.op.as_str()) {
            return Err(Error::Config(format!(
                "unknown tone mapping operator {:?}; valid: {}",
                self.op,
                tonemap::ALL_OPERATOR_NAMES.join(", ")
            )));
        }
        if let Some(c) = &self.colour_mode {
            ColourMode::parse(c)?;
        }
        if let Some(a) = self.aperture {
            in_range("aperture", " steps", a, APERTURE_RANGE.0, APERTURE_RANGE.1)?;
        }
        if let Some(c) = self.contrast {
            contrast_ok("contrast", c)?;
        }
        if let Some(x) = self.exponent {
            if !(x > 0.0 && x <= 1.0) {
                return Err(Error::Config(format!(
                    "exponent must be in (0, 1], got {x}"
                )));
            }
        }
        if let Some(c) = self.atmosphere {
            in_range(
                "atmosphere factor",
                "",
                c,
                ATMOSPHERE_RANGE.0,
                ATMOSPHERE_RANGE.1,
            )?;
        }
        if let Some(m) = self.m {
            in_range("Schlick M", "", m, SCHLICK_M_RANGE.0, SCHLICK_M_RANGE.1)?;
        }
        in_range(
            "display maximum luminance",
            " cd/m²",
            self.display_max_cd_m2,
            DISPLAY_MAX_RANGE_CD_M2.0,
            DISPLAY_MAX_RANGE_CD_M2.1,
        )?;
        contrast_ok("display contrast", self.display_contrast)?;
        self.display()?.validate()?;
        Ok(())
    }

    /// The library's operator parameters.
    pub fn params(&self) -> Result<Params> {
        Ok(Params {
            colour_mode: self
                .colour_mode
                .as_deref()
                .map(ColourMode::parse)
                .transpose()?,
            aperture: self.aperture,
            contrast: self.contrast,
            exponent: self.exponent,
            atmosphere: self.atmosphere,
            m: self.m,
            ..Default::default()
        })
    }

    /// The display.
    pub fn display(&self) -> Result<Display> {
        let encoding = match self.encoding.as_str() {
            "srgb" => Encoding::Srgb,
            "gamma" => Encoding::Gamma(self.gamma),
            e => {
                return Err(Error::Config(format!(
                    "unknown encoding {e:?}; valid: srgb, gamma"
                )))
            }
        };
        Ok(Display {
            max_luminance_cd_m2: self.display_max_cd_m2,
            contrast: self.display_contrast,
            encoding,
        })
    }
}

/// [`encode_8bit`] as a step function: `thresholds[k-1]` is the smallest f32 in [0, 1]
/// whose code is ≥ k (found by bisection over the f32 bit patterns). A code is a table
/// look-up on the top bits of the f32 (the code at the start of that run of
/// 2^[`BUCKET_SHIFT`] consecutive floats) stepped past any thresholds inside the run, so it
/// equals the binary search over `thresholds` exactly and costs no `powf`. Equal to
/// `encode_8bit` wherever that is monotone in n (checked around every threshold and on
/// random values by the tests, and over every f32 in [0, 1] by an ignored exhaustive test).
pub struct Encoder8 {
    thresholds: [f32; 255],
    /// Code of the first f32 of each bucket of consecutive bit patterns.
    base: Vec<u8>,
}

/// log2 of the number of consecutive f32 bit patterns per [`Encoder8`] bucket.
const BUCKET_SHIFT: u32 = 12;

impl Encoder8 {
    /// The table for `encoding`.
    pub fn new(encoding: Encoding) -> Self {
        let one = 1.0f32.to_bits();
        let mut thresholds = [0.0f32; 255];
        for (i, t) in thresholds.iter_mut().enumerate() {
            let k = i as u8 + 1;
            // Smallest bits b in [0, one] with code(b) ≥ k (one+1 if none).
            let (mut lo, mut hi) = (0u32, one + 1);
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if encode_8bit(encoding, f32::from_bits(mid)) >= k {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *t = if lo > one {
                f32::INFINITY
            } else {
                f32::from_bits(lo)
            };
        }
        let base = (0..=(one >> BUCKET_SHIFT))
            .map(|i| {
                let v = f32::from_bits(i << BUCKET_SHIFT);
                thresholds.partition_point(|&t| t <= v) as u8
            })
            .collect();
        Encoder8 { thresholds, base }
    }

    /// The 8-bit code of linear n (clipped to [0, 1]; NaN → 0).
    #[inline]
    pub fn code(&self, n: f32) -> u8 {
        let v = if n > 0.0 { n.min(1.0) } else { 0.0 };
        let mut k = self.base[(v.to_bits() >> BUCKET_SHIFT) as usize] as usize;
        while k < 255 && self.thresholds[k] <= v {
            k += 1;
        }
        k as u8
    }

    /// Encode linear display values to 8-bit codes, `channels` = 3 (RGB) or 4 (RGBA with
    /// alpha 255), rows of `width` pixels in parallel.
    pub fn encode(&self, display_linear: &[[f32; 3]], width: usize, channels: usize) -> Vec<u8> {
        assert!(channels == 3 || channels == 4);
        let mut bytes = vec![255u8; display_linear.len() * channels];
        let row = width.max(1);
        bytes
            .par_chunks_mut(row * channels)
            .zip(display_linear.par_chunks(row))
            .for_each(|(o, src)| {
                for (o, c) in o.chunks_exact_mut(channels).zip(src) {
                    for i in 0..3 {
                        o[i] = self.code(c[i]);
                    }
                }
            });
        bytes
    }
}

/// Longest side of the preview image shown while a slider is being dragged, pixels.
pub const PREVIEW_MAX_SIDE: usize = 512;

/// `img` box-filtered by an integer `factor`: each preview pixel is the mean of the (up to)
/// factor×factor linear pixels it covers (edge blocks average the pixels they have).
pub fn box_downscale(img: &RadianceImage, factor: usize) -> RadianceImage {
    let f = factor.max(1);
    let (w, h) = (img.width, img.height);
    let (pw, ph) = (w.div_ceil(f), h.div_ceil(f));
    let mut out = RadianceImage::new(pw, ph);
    out.meta = img.meta.clone();
    out.rgb
        .par_chunks_mut(pw.max(1))
        .enumerate()
        .for_each(|(py, row)| {
            let ys = py * f..((py + 1) * f).min(h);
            for (px, o) in row.iter_mut().enumerate() {
                let xs = px * f..((px + 1) * f).min(w);
                let mut acc = [0.0f64; 3];
                for y in ys.clone() {
                    for c in &img.rgb[y * w + xs.start..y * w + xs.end] {
                        for i in 0..3 {
                            acc[i] += c[i] as f64;
                        }
                    }
                }
                let n = (ys.len() * xs.len()) as f64;
                *o = acc.map(|a| (a / n) as f32);
            }
        });
    out
}

/// A preview: the box-filtered image and its factor (full-resolution pixels per side of a
/// preview pixel).
pub struct Preview {
    /// The downscaled linear image (cd/m² when absolute).
    pub image: RadianceImage,
    /// Downscale factor.
    pub factor: usize,
}

/// One encoded frame.
pub struct Frame {
    /// The mapping (display-linear values and report) of the pixels sent.
    pub mapped: Mapped,
    /// 8-bit codes, RGB or RGBA.
    pub bytes: Vec<u8>,
    /// Seconds spent mapping and encoding.
    pub secs: [f64; 2],
    /// Full-resolution pixels per side of a frame pixel (1: the exact frame).
    pub factor: usize,
}

/// An image with its statistics, computed once; [`Session::map`] per parameter set.
pub struct Session {
    /// The image (cd/m² when absolute).
    pub image: RadianceImage,
    /// Its statistics (diffusors from the image metadata).
    pub stats: ImageStats,
    /// The drag preview, when the image is larger than [`PREVIEW_MAX_SIDE`].
    pub preview: Option<Preview>,
    /// The last encoder built (building one costs a few ms; the encoding rarely changes).
    encoder: std::sync::Mutex<Option<(Encoding, std::sync::Arc<Encoder8>)>>,
}

impl Session {
    /// Compute the statistics of `image` (fails for empty, non-finite or black images).
    pub fn new(image: RadianceImage) -> Result<Self> {
        let stats = ImageStats::from_image(&image)?;
        stats.require_nonblack()?;
        let long = image.width.max(image.height);
        let preview = (long > PREVIEW_MAX_SIDE).then(|| {
            let factor = long.div_ceil(PREVIEW_MAX_SIDE);
            Preview {
                image: box_downscale(&image, factor),
                factor,
            }
        });
        Ok(Session {
            image,
            stats,
            preview,
            encoder: Default::default(),
        })
    }

    /// The curve for `p` (validated first), from the full image's statistics.
    fn prepare(&self, p: &ViewParams) -> Result<tonemap::Prepared> {
        p.validate()?;
        tonemap::by_name(&p.op, &p.params()?)?.prepare(&self.stats, &p.display()?)
    }

    /// The encoder for `enc`, cached.
    fn encoder(&self, enc: Encoding) -> std::sync::Arc<Encoder8> {
        let mut c = self.encoder.lock().unwrap_or_else(|e| e.into_inner());
        match &*c {
            Some((e, t)) if *e == enc => t.clone(),
            _ => {
                let t = std::sync::Arc::new(Encoder8::new(enc));
                *c = Some((enc, t.clone()));
                t
            }
        }
    }

    /// Map with `p` (validated first).
    pub fn map(&self, p: &ViewParams) -> Result<Mapped> {
        self.prepare(p)?.apply(&self.image)
    }

    /// Map with `p` and encode to 8-bit codes (`channels` 3: RGB, 4: RGBA) with the PNG
    /// writer's per-value function ([`crate::color::encode_8bit`]), rows in
    /// parallel. With `preview` (and an image larger than [`PREVIEW_MAX_SIDE`]) the
    /// box-filtered preview is mapped instead, with the same curve (prepared from the full
    /// image's statistics; a blur pre-step's σ is divided by the factor), so its codes are
    /// exact for its own pixels; the clipped fraction in its report is the preview's.
    pub fn map_frame(&self, p: &ViewParams, channels: usize, preview: bool) -> Result<Frame> {
        let t0 = std::time::Instant::now();
        let mut prepared = self.prepare(p)?;
        let (mapped, factor) = match (&self.preview, preview) {
            (Some(pv), true) => {
                prepared.blur_sigma_px = prepared.blur_sigma_px.map(|s| s / pv.factor as f64);
                (prepared.apply(&pv.image)?, pv.factor)
            }
            _ => (prepared.apply(&self.image)?, 1),
        };
        let t1 = std::time::Instant::now();
        let bytes = self.encoder(p.display()?.encoding).encode(
            &mapped.display_linear,
            mapped.width,
            channels,
        );
        let t2 = std::time::Instant::now();
        Ok(Frame {
            mapped,
            bytes,
            secs: [(t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64()],
            factor,
        })
    }

    /// The exact frame as RGB codes: the same bytes as [`crate::image::png::encode_rgb8`].
    pub fn map_rgb8(&self, p: &ViewParams) -> Result<(Mapped, Vec<u8>, [f64; 2])> {
        let f = self.map_frame(p, 3, false)?;
        Ok((f.mapped, f.bytes, f.secs))
    }

    /// The pixel luminance histogram regrouped into `bins` equal log2 bins between the
    /// smallest and largest non-empty bin: `(log2 of the lower edge in cd/m², log2 width,
    /// counts)`. Bin 0 of the library histogram (Y = 0 and Y ≤ max·2⁻³⁰) is left out.
    pub fn log_histogram(&self, bins: usize) -> (f64, f64, Vec<u64>) {
        let h = &self.stats.histogram;
        let lum = &h.luminance;
        let first = lum.iter().skip(1).position(|&c| c > 0).map(|i| i + 1);
        let last = lum.iter().rposition(|&c| c > 0);
        let (Some(first), Some(last)) = (first, last) else {
            return (0.0, 1.0, vec![0; bins.max(1)]);
        };
        let bins = bins.max(1);
        let lo = h.log2_lo + (first as f64 - 0.5) * h.bin_width;
        let hi = h.log2_lo + (last as f64 + 0.5) * h.bin_width;
        let width = ((hi - lo) / bins as f64).max(1e-9);
        let mut out = vec![0u64; bins];
        for (k, &c) in lum.iter().enumerate().take(last + 1).skip(first) {
            let centre = h.log2_lo + k as f64 * h.bin_width;
            let i = (((centre - lo) / width) as usize).min(bins - 1);
            out[i] += c;
        }
        (lo, width, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_errors() {
        let p = ViewParams {
            aperture: Some(-1.5),
            contrast: Some(30.0),
            ..Default::default()
        };
        let t = serde_json::to_string(&p).unwrap();
        assert_eq!(ViewParams::from_json(&t, "t").unwrap(), p);
        for bad in [
            r#"{"op":"nope"}"#,
            r#"{"aperture": 99}"#,
            r#"{"contrast": 1}"#,
            r#"{"display_max_cd_m2": -1}"#,
            r#"{"colour_mode": "purple"}"#,
            r#"{"typo": 1}"#,
            r#"{"m": 0}"#,
        ] {
            let e = ViewParams::from_json(bad, "req").unwrap_err().to_string();
            assert!(e.contains("req"), "{bad}: {e}");
        }
    }

    #[test]
    fn parallel_encoding_is_the_png_writers() {
        let mut img = RadianceImage::new(37, 11);
        for (i, c) in img.rgb.iter_mut().enumerate() {
            let v = (i as f32 * 0.37).sin().abs() * 1e3 + 1e-3 * i as f32;
            *c = [v, 0.5 * v, 0.01 * v];
        }
        img.meta.units = crate::image::Units::AbsoluteCdM2;
        let s = Session::new(img).unwrap();
        for enc in ["srgb", "gamma"] {
            let p = ViewParams {
                encoding: enc.into(),
                ..Default::default()
            };
            let (m, bytes, _) = s.map_rgb8(&p).unwrap();
            let want =
                crate::image::png::encode_rgb8(&m.display_linear, p.display().unwrap().encoding);
            assert_eq!(bytes, want, "{enc}");
        }
    }

    #[test]
    fn rgba_frame_is_rgb_plus_opaque_alpha() {
        let mut img = RadianceImage::new(9, 5);
        for (i, c) in img.rgb.iter_mut().enumerate() {
            *c = [i as f32 + 0.5, 2.0 * i as f32, 1.0];
        }
        img.meta.units = crate::image::Units::AbsoluteCdM2;
        let s = Session::new(img).unwrap();
        let p = ViewParams::default();
        let (_, rgb, _) = s.map_rgb8(&p).unwrap();
        let f = s.map_frame(&p, 4, true).unwrap();
        assert_eq!(f.factor, 1, "small images have no preview");
        let want: Vec<u8> = rgb
            .chunks(3)
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect();
        assert_eq!(f.bytes, want);
    }

    #[test]
    fn preview_is_the_box_filtered_image_mapped_with_the_full_curve() {
        // 1100×530: factor ceil(1100/512) = 3, preview 367×177 with partial edge blocks.
        let (w, h) = (1100usize, 530usize);
        let mut img = RadianceImage::new(w, h);
        for (i, c) in img.rgb.iter_mut().enumerate() {
            let v = 1e-2 * ((i % 977) as f32 * 0.011).exp();
            *c = [v, 0.7 * v, 0.2 * v + 0.01];
        }
        img.meta.units = crate::image::Units::AbsoluteCdM2;
        let s = Session::new(img).unwrap();
        let pv = s.preview.as_ref().unwrap();
        assert_eq!((pv.factor, pv.image.width, pv.image.height), (3, 367, 177));
        // A full block and the bottom-right partial block (2×2 pixels) are means.
        let mean = |x0: usize, y0: usize, x1: usize, y1: usize| {
            let mut a = 0.0f64;
            for y in y0..y1 {
                for x in x0..x1 {
                    a += s.image.rgb[y * w + x][0] as f64;
                }
            }
            a / ((x1 - x0) * (y1 - y0)) as f64
        };
        let at = |x: usize, y: usize| pv.image.rgb[y * 367 + x][0] as f64;
        assert!((at(5, 7) - mean(15, 21, 18, 24)).abs() <= 1e-6 * at(5, 7));
        assert!((at(366, 176) - mean(1098, 528, 1100, 530)).abs() <= 1e-6 * at(366, 176));
        let p = ViewParams {
            aperture: Some(0.5),
            ..Default::default()
        };
        let f = s.map_frame(&p, 3, true).unwrap();
        assert_eq!((f.factor, f.mapped.width, f.mapped.height), (3, 367, 177));
        let prepared = tonemap::by_name(&p.op, &p.params().unwrap())
            .unwrap()
            .prepare(&s.stats, &p.display().unwrap())
            .unwrap();
        let want = prepared.apply(&pv.image).unwrap();
        let enc = p.display().unwrap().encoding;
        assert_eq!(
            f.bytes,
            crate::image::png::encode_rgb8(&want.display_linear, enc)
        );
        assert_eq!(f.mapped.report.derived, prepared.derived);
        // The exact frame is the full image.
        let full = s.map_frame(&p, 3, false).unwrap();
        assert_eq!((full.factor, full.mapped.width), (1, w));
    }

    fn check_encoder(enc: Encoding, values: impl Iterator<Item = f32>) {
        let e = Encoder8::new(enc);
        for v in values {
            assert_eq!(e.code(v), encode_8bit(enc, v), "{enc:?} at {v:e}");
        }
    }

    #[test]
    fn encoder_table_matches_encode_8bit() {
        for enc in [Encoding::Srgb, Encoding::Gamma(2.2), Encoding::Gamma(1.0)] {
            let e = Encoder8::new(enc);
            // Around every threshold, the specials, and a pseudo-random sweep.
            let near = e.thresholds.iter().filter(|t| t.is_finite()).flat_map(|t| {
                let b = t.to_bits();
                [b.saturating_sub(2), b.saturating_sub(1), b, b + 1, b + 2].map(f32::from_bits)
            });
            let special = [0.0, -0.0, -1.0, 1.0, 1.5, f32::NAN, f32::INFINITY, 1e-30];
            let mut x = 0x9e3779b9u32;
            let random = (0..200_000).map(move |_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                f32::from_bits(x % 0x3f80_0001)
            });
            check_encoder(enc, near.chain(special).chain(random));
        }
    }

    /// Every f32 in [0, 1] (about 10⁹ values; run with `--ignored`, ~1 min).
    #[test]
    #[ignore]
    fn encoder_table_exhaustive() {
        for enc in [Encoding::Srgb, Encoding::Gamma(2.2)] {
            let e = Encoder8::new(enc);
            let bad = (0..=1.0f32.to_bits())
                .into_par_iter()
                .filter(|&b| e.code(f32::from_bits(b)) != encode_8bit(enc, f32::from_bits(b)))
                .count();
            assert_eq!(bad, 0, "{enc:?}");
        }
    }

    #[test]
    fn histogram_keeps_every_nonzero_pixel() {
        let mut img = RadianceImage::new(8, 4);
        for (i, c) in img.rgb.iter_mut().enumerate() {
            let v = if i == 0 {
                0.0
            } else {
                (i as f32).exp2() * 1e-3
            };
            *c = [v, v, v];
        }
        img.meta.units = crate::image::Units::AbsoluteCdM2;
        let s = Session::new(img).unwrap();
        let (_, _, h) = s.log_histogram(50);
        let want = s
            .image
            .luminance()
            .iter()
            .filter(|&&y| s.stats.histogram.bin_of(y as f64) > 0)
            .count();
        assert!(want >= 29, "{want}");
        assert_eq!(h.iter().sum::<u64>(), want as u64);
        assert!(h[0] > 0 && h[49] > 0);
    }
}
