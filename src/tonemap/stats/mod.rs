//! Image statistics, computed once per image and shared by every operator
//! (Radiance's `tmAddHisto` stage): [`ImageStats`] assembled from two passes over the
//! pixels (the largest channel first, then the fused pass with the histogram) and the
//! diffusor readings.
//!
//! Parallel but deterministic (pass.rs: how): the same image gives the same statistics for
//! any thread count.

mod histogram;
mod max_component;
mod median;
mod pass;

pub use histogram::{bin_of, BinTable, LogHistogram, HIST_BINS, HIST_BIN_WIDTH, HIST_OCTAVES};
pub use median::{median, median_std_error};

use crate::image::{RadianceImage, Units};
use crate::{Error, Result};

/// Pixels per chunk of the deterministic parallel sums.
pub const CHUNK: usize = 4096;
/// A pixel counts as self-emitting when any of its samples' first hits was an emitter. Not
/// "most samples": a pixel on the edge of a 20 000 cd/m² bulb that sees it in 30 % of its
/// samples is still ~6000 cd/m², far above every lit surface, and would set `Lmax` for the
/// non-emitting variant and leave the image dark (`scenes/lamp-visible.gltf`).
pub const EMITTER_FRACTION_THRESHOLD: f32 = 0.0;

/// Radiance `pfilt`'s "hot" threshold, 100 W/sr/m² × 179 lm/W ≈ 17 900 cd/m².
pub const DEFAULT_HOT_CD_M2: f64 = 17_900.0;

/// Options of the statistics pass.
#[derive(Debug, Clone)]
pub struct StatsOptions {
    /// `hot` of the pfilt-style mean (only `0 < Y < hot` is averaged), cd/m².
    pub hot_cd_m2: f64,
    /// Diffusor illuminances in lux; `None` takes them from the image metadata.
    pub diffusors_lux: Option<Vec<f64>>,
}

impl Default for StatsOptions {
    fn default() -> Self {
        StatsOptions {
            hot_cd_m2: DEFAULT_HOT_CD_M2,
            diffusors_lux: None,
        }
    }
}

/// Everything the operators read about an image.
#[derive(Debug, Clone)]
pub struct ImageStats {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Units of the pixel values.
    pub units: Units,
    /// Largest channel value over all pixels.
    pub max_component: f64,
    /// Largest pixel luminance Y.
    pub max_luminance: f64,
    /// Smallest non-zero luminance (0 if none).
    pub min_nonzero_luminance: f64,
    /// Smallest non-zero channel value (0 if none).
    pub min_nonzero_component: f64,
    /// Arithmetic mean luminance over all pixels (zeros included).
    pub mean_luminance: f64,
    /// The `hot` used for [`Self::mean_luminance_below_hot`], cd/m².
    pub hot_cd_m2: f64,
    /// pfilt-style mean over pixels with `0 < Y < hot` (0 if none).
    pub mean_luminance_below_hot: f64,
    /// `exp(mean ln Y)` over pixels with `Y > 1e-7` (0 if none).
    pub log_average: f64,
    /// Largest scotopic luminance V.
    pub max_scotopic: f64,
    /// Number of pixels with `emitter_fraction > EMITTER_FRACTION_THRESHOLD` (0 without a mask).
    pub emitter_pixels: usize,
    /// Largest channel value over non-emitting pixels (`None`: no mask, or all emitters).
    pub max_component_non_emitting: Option<f64>,
    /// Largest luminance over non-emitting pixels (`None`: no mask, or all emitters).
    pub max_luminance_non_emitting: Option<f64>,
    /// The base-2 log histogram (component and pixel unit).
    pub histogram: LogHistogram,
    /// Diffusor illuminances, lux.
    pub diffusors_lux: Vec<f64>,
    /// Median diffusor illuminance, lux.
    pub median_diffusor_lux: Option<f64>,
    /// Standard errors of [`Self::diffusors_lux`] (`None`: not known, e.g. given as bare numbers).
    pub diffusor_std_errors_lux: Option<Vec<f64>>,
    /// Standard error of the median diffusor illuminance, lux (see [`median_std_error`]).
    pub median_diffusor_std_error_lux: Option<f64>,
    /// Standard error of [`Self::mean_luminance`], `sqrt(Σ var_i)/N`, cd/m² (`None`: the
    /// image has no variance channel).
    pub mean_luminance_std_error: Option<f64>,
    /// Standard error of [`Self::mean_luminance_below_hot`], cd/m² (pixel set taken as fixed).
    pub mean_luminance_below_hot_std_error: Option<f64>,
    /// Standard error of [`Self::log_average`] by the delta method:
    /// `Var(ln Y_i) ≈ var_i/Y_i²`, SE = `Lwa·sqrt(Σ var_i/Y_i²)/N_ln`, cd/m².
    pub log_average_std_error: Option<f64>,
}

impl ImageStats {
    /// Statistics with default options (hot = 17 900 cd/m², diffusors from the metadata).
    pub fn from_image(img: &RadianceImage) -> Result<Self> {
        Self::from_image_with(img, &StatsOptions::default())
    }

    /// Statistics of `img`. Fails for an empty image, a size mismatch, or NaN/infinite
    /// pixels (negative channels are clamped to 0).
    pub fn from_image_with(img: &RadianceImage, opts: &StatsOptions) -> Result<Self> {
        let n = img.rgb.len();
        if n == 0 || n != img.width * img.height {
            return Err(Error::Config(format!(
                "image has {} pixels, expected {}×{} (> 0)",
                n, img.width, img.height
            )));
        }
        let max_c = match max_component::max_component_checked(&img.rgb) {
            Ok(m) => m,
            Err(i) => {
                return Err(Error::Config(format!(
                    "pixel ({}, {}) is not finite ({:?}): cannot tone map NaN or infinite radiance",
                    i % img.width,
                    i / img.width,
                    img.rgb[i]
                )))
            }
        };
        if !(opts.hot_cd_m2 > 0.0) {
            return Err(Error::Config(format!(
                "hot must be > 0 cd/m², got {}",
                opts.hot_cd_m2
            )));
        }
        let mask = img.emitter_fraction.as_deref().filter(|m| m.len() == n);
        let var = img.variance.as_deref().filter(|v| v.len() == n);
        let hot = opts.hot_cd_m2;
        let (t, histogram) = pass::fused_pass(&img.rgb, mask, var, hot, max_c);
        let n_f = n as f64;
        let diffusors_lux = match &opts.diffusors_lux {
            Some(d) => d.clone(),
            None => img
                .meta
                .diffusors
                .iter()
                .map(|d| d.illuminance_lux)
                .collect(),
        };
        let diffusor_std_errors_lux: Option<Vec<f64>> = match &opts.diffusors_lux {
            Some(_) => None,
            None => Some(img.meta.diffusors.iter().map(|d| d.std_error_lux).collect()),
        };
        let median_diffusor_lux = median(&diffusors_lux);
        let median_diffusor_std_error_lux =
            median_std_error(&diffusors_lux, diffusor_std_errors_lux.as_deref());
        let log_average = if t.n_ln > 0 {
            (t.sum_ln / t.n_ln as f64).exp()
        } else {
            0.0
        };
        let has_ne = mask.is_some() && t.n_ne > 0;
        Ok(ImageStats {
            width: img.width,
            height: img.height,
            units: img.meta.units,
            max_component: max_c,
            max_luminance: t.max_y,
            min_nonzero_luminance: if t.min_y.is_finite() { t.min_y } else { 0.0 },
            min_nonzero_component: if t.min_c.is_finite() { t.min_c } else { 0.0 },
            mean_luminance: t.sum_y / n_f,
            hot_cd_m2: hot,
            mean_luminance_below_hot: if t.n_hot > 0 {
                t.sum_hot / t.n_hot as f64
            } else {
                0.0
            },
            log_average,
            mean_luminance_std_error: var.map(|_| t.var_y.max(0.0).sqrt() / n_f),
            mean_luminance_below_hot_std_error: var
                .filter(|_| t.n_hot > 0)
                .map(|_| t.var_hot.max(0.0).sqrt() / t.n_hot as f64),
            log_average_std_error: var
                .filter(|_| t.n_ln > 0)
                .map(|_| log_average * t.var_ln.max(0.0).sqrt() / t.n_ln as f64),
            max_scotopic: t.max_v,
            emitter_pixels: t.emit,
            max_component_non_emitting: has_ne.then_some(t.max_c_ne),
            max_luminance_non_emitting: has_ne.then_some(t.max_y_ne),
            histogram,
            diffusors_lux,
            median_diffusor_lux,
            diffusor_std_errors_lux,
            median_diffusor_std_error_lux,
        })
    }

    /// Replace the diffusor illuminances (lux) and their median.
    /// Their standard errors are unknown afterwards (use [`Self::with_diffusor_readings`]).
    pub fn with_diffusors(mut self, lux: &[f64]) -> Self {
        self.diffusors_lux = lux.to_vec();
        self.median_diffusor_lux = median(lux);
        self.diffusor_std_errors_lux = None;
        self.median_diffusor_std_error_lux = None;
        self
    }

    /// Replace the diffusor illuminances and their standard errors (both lux, same
    /// length; otherwise the errors are dropped).
    pub fn with_diffusor_readings(mut self, lux: &[f64], std_errors_lux: &[f64]) -> Self {
        self = self.with_diffusors(lux);
        if std_errors_lux.len() == lux.len() {
            self.diffusor_std_errors_lux = Some(std_errors_lux.to_vec());
            self.median_diffusor_std_error_lux = median_std_error(lux, Some(std_errors_lux));
        }
        self
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// Error unless the image has some light.
    pub fn require_nonblack(&self) -> Result<()> {
        if self.max_component > 0.0 && self.max_luminance > 0.0 {
            Ok(())
        } else {
            Err(Error::Config(
                "the image is all black: there is no luminance to tone map".into(),
            ))
        }
    }

    /// Error for an operator that needs absolute units when the image is relative.
    pub fn require_absolute(&self, op: &str) -> Result<()> {
        match self.units {
            Units::AbsoluteCdM2 => Ok(()),
            Units::Relative => Err(Error::Config(format!(
                "{op} needs absolute units (cd/m²) but the image has relative units; pass \
                 --units-scale K (cd/m² per unit) or --assume-absolute"
            ))),
            Units::IlluminanceLux => Err(Error::Config(format!(
                "{op} maps luminance (cd/m²) but the image holds illuminance (lux); show it with \
                 `tonemeter falsecolor`"
            ))),
        }
    }
}
