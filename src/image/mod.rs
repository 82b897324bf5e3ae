//! Images in absolute photometric units and their luminance statistics.
//!
//! A [`RadianceImage`] is what the film develops and what the EXR reader returns: linear
//! Rec.709 RGB per pixel, in cd/m² when `meta.units` is absolute, plus optional per-pixel
//! emitter fraction and variance. Nothing here knows about rendering.

use crate::color::luminance;

pub mod exr;
pub mod png;

/// What the pixel values mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Units {
    /// Every channel is in cd/m² (tonemeter's renders, or a user-given `--units-scale`).
    AbsoluteCdM2,
    /// Unknown scale (an EXR from another renderer without a `whiteLuminance`/units attribute).
    Relative,
    /// Every channel is an illuminance in lux (an illuminance image: what a diffusor on the
    /// surface would read), not a luminance.
    IlluminanceLux,
}

/// In words, for messages: "absolute (cd/m²)", "relative (no absolute scale)" or
/// "illuminance (lux)".
impl std::fmt::Display for Units {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Units::AbsoluteCdM2 => "absolute (cd/m²)",
            Units::Relative => "relative (no absolute scale)",
            Units::IlluminanceLux => "illuminance (lux)",
        })
    }
}

/// One diffusor's reading, as carried with an image (EXR header, JSON report).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DiffusorReading {
    /// Name.
    pub name: String,
    /// World position, metres.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Illuminance E (the Y of the RGB irradiance), lux.
    pub illuminance_lux: f64,
    /// Standard error of `illuminance_lux`, lux.
    pub std_error_lux: f64,
    /// RGB irradiance per channel, lux.
    pub irradiance_rgb: [f64; 3],
    /// Number of hemisphere samples taken.
    pub samples: u64,
    /// Where the diffusor came from (gltf, sidecar, cli, auto).
    pub source: String,
    /// A warning (inside geometry, moved off a surface), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
}

impl DiffusorReading {
    /// A reading for tests: `name`, `e` ± `se` lux at the origin facing +Y, 100 samples.
    #[cfg(test)]
    pub(crate) fn for_test(name: &str, e: f64, se: f64) -> Self {
        DiffusorReading {
            name: name.into(),
            position: [0.0; 3],
            normal: [0.0, 1.0, 0.0],
            illuminance_lux: e,
            std_error_lux: se,
            irradiance_rgb: [e; 3],
            samples: 100,
            source: "cli".into(),
            warning: None,
        }
    }
}

/// Metadata carried with an image.
#[derive(Debug, Clone)]
pub struct ImageMeta {
    /// Units of the pixel values.
    pub units: Units,
    /// Samples per pixel, if rendered.
    pub spp: Option<u32>,
    /// Seed, if rendered.
    pub seed: Option<u64>,
    /// Scene file, if rendered.
    pub scene: Option<String>,
    /// Camera name, if rendered.
    pub camera: Option<String>,
    /// Diffusor readings that belong to this image.
    pub diffusors: Vec<DiffusorReading>,
}

impl Default for ImageMeta {
    fn default() -> Self {
        ImageMeta {
            units: Units::Relative,
            spp: None,
            seed: None,
            scene: None,
            camera: None,
            diffusors: Vec::new(),
        }
    }
}

/// A linear RGB image, row-major, top row first.
#[derive(Debug, Clone)]
pub struct RadianceImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Per-pixel linear Rec.709 RGB (cd/m² per channel when absolute).
    pub rgb: Vec<[f32; 3]>,
    /// Per-pixel fraction of samples whose first hit was self-emitting, in [0, 1].
    pub emitter_fraction: Option<Vec<f32>>,
    /// Per-pixel variance of the pixel's mean luminance estimate, (cd/m²)².
    pub variance: Option<Vec<f32>>,
    /// Per-pixel variance of each channel's mean estimate (R, G, B), (cd/m²)²: what the
    /// colour test of [`crate::compare`] needs.
    pub channel_variance: Option<Vec<[f32; 3]>>,
    /// Units, render settings, diffusor readings.
    pub meta: ImageMeta,
}

impl RadianceImage {
    /// A black image with default metadata.
    pub fn new(width: usize, height: usize) -> Self {
        RadianceImage {
            width,
            height,
            rgb: vec![[0.0; 3]; width * height],
            emitter_fraction: None,
            variance: None,
            channel_variance: None,
            meta: ImageMeta::default(),
        }
    }

    /// Pixel luminances Y, same unit as the channels.
    pub fn luminance(&self) -> Vec<f32> {
        self.rgb.iter().map(|&c| luminance(c)).collect()
    }

    /// Index of the first pixel that is NaN, infinite or negative, if any.
    pub fn first_invalid_pixel(&self) -> Option<usize> {
        self.rgb
            .iter()
            .position(|c| c.iter().any(|v| !v.is_finite() || *v < 0.0))
    }
}

/// Luminance statistics of an image (the report's `image.luminance_cd_m2`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LuminanceStats {
    /// Smallest non-zero luminance (0 if the image is black).
    pub min_nonzero: f64,
    /// Largest luminance.
    pub max: f64,
    /// Arithmetic mean over all pixels (zeros included).
    pub mean: f64,
    /// Log average exp(mean ln Y) over pixels with Y > 1e-7 cd/m² (Radiance pcond's lower
    /// limit; docs/operators.md); 0 if none.
    pub log_mean: f64,
    /// Median over all pixels (mean of the two middle values for an even count).
    pub median: f64,
}

/// Luminance below which a pixel is left out of the log average (Radiance `pcond`'s LMIN).
pub const LOG_AVERAGE_MIN_CD_M2: f64 = 1e-7;

impl LuminanceStats {
    /// Compute the statistics of a luminance buffer. Sequential sums in f64: the result
    /// does not depend on the thread count.
    pub fn compute(y: &[f32]) -> Self {
        if y.is_empty() {
            return LuminanceStats {
                min_nonzero: 0.0,
                max: 0.0,
                mean: 0.0,
                log_mean: 0.0,
                median: 0.0,
            };
        }
        let (mut sum, mut log_sum, mut log_n) = (0.0f64, 0.0f64, 0usize);
        let (mut min_nz, mut max) = (f64::INFINITY, 0.0f64);
        for &v in y {
            let v = v as f64;
            sum += v;
            if v > 0.0 && v < min_nz {
                min_nz = v;
            }
            if v > max {
                max = v;
            }
            if v > LOG_AVERAGE_MIN_CD_M2 {
                log_sum += v.ln();
                log_n += 1;
            }
        }
        let mut sorted = y.to_vec();
        let n = sorted.len();
        let median = {
            let (_, &mut hi, _) = sorted.select_nth_unstable_by(n / 2, f32::total_cmp);
            if n % 2 == 1 {
                hi as f64
            } else {
                let lo = sorted[..n / 2]
                    .iter()
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max);
                0.5 * (lo as f64 + hi as f64)
            }
        };
        LuminanceStats {
            min_nonzero: if min_nz.is_finite() { min_nz } else { 0.0 },
            max,
            mean: sum / n as f64,
            log_mean: if log_n > 0 {
                (log_sum / log_n as f64).exp()
            } else {
                0.0
            },
            median,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn stats_match_operators_md_vector() {
        let y = [0.0f32, 0.01, 0.1, 1.0, 10.0, 50.0, 100.0, 1000.0];
        let s = LuminanceStats::compute(&y);
        assert!((s.mean - 145.139).abs() < 1e-3);
        assert!((s.log_mean - 4.69117).abs() < 1e-4);
        assert_eq!(s.max, 1000.0);
        assert!((s.min_nonzero - 0.01).abs() < 1e-9);
        assert!((s.median - 5.5).abs() < 1e-6);
    }
}
