//! Image statistics, computed once per image and shared by every operator
//! (Radiance's `tmAddHisto` stage).
//!
//! Parallel but deterministic: floating-point sums are taken over fixed chunks of
//! [`CHUNK`] pixels, collected by index and added sequentially (a rayon float reduction's
//! grouping, and so its rounding, depends on the thread count); maxima, minima and integer
//! histogram counts do not depend on the order.

use super::fastmath;
use crate::color::{luminance_f64, scotopic_luminance};
use crate::image::{RadianceImage, Units, LOG_AVERAGE_MIN_CD_M2};
use crate::{Error, Result};
use rayon::prelude::*;

/// Pixels per chunk of the deterministic parallel sums.
pub const CHUNK: usize = 4096;
/// Pixels whose ln Y [`fused_pass`] computes ahead of the rest of their statistics.
const LN_BLOCK: usize = 64;
/// Octaves covered by the base-2 log histogram below the largest component (docs/operators.md,
/// min-info-loss).
pub const HIST_OCTAVES: f64 = 30.0;
/// A pixel counts as self-emitting when any of its samples' first hits was an emitter. Not
/// "most samples": a pixel on the edge of a 20 000 cd/m² bulb that sees it in 30 % of its
/// samples is still ~6000 cd/m², far above every lit surface, and would set `Lmax` for the
/// non-emitting variant and leave the image dark (`scenes/lamp-visible.gltf`).
pub const EMITTER_FRACTION_THRESHOLD: f32 = 0.0;

/// Width of one histogram bin in log2 units (thesis example d = 0.005).
pub const HIST_BIN_WIDTH: f64 = 0.005;
/// Number of histogram bins, `round(30/d) + 1`.
pub const HIST_BINS: usize = 6001;
/// Radiance `pfilt`'s "hot" threshold, 100 W/sr/m² × 179 lm/W ≈ 17 900 cd/m².
pub const DEFAULT_HOT_CD_M2: f64 = 17_900.0;

/// Median of a list (numpy convention: mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The base-2 log histogram of min-info-loss (docs/operators.md), for the component and the
/// pixel unit.
#[derive(Debug, Clone)]
pub struct LogHistogram {
    /// Lower end `lo = top·2^-30`; values ≤ lo (zeros included) go to bin 0.
    pub lo: f64,
    /// log2 of `lo`.
    pub log2_lo: f64,
    /// Bin width d in log2 units.
    pub bin_width: f64,
    /// Component unit: one entry per R, G, B value (3 per pixel), `HIST_BINS` bins.
    pub component: Vec<u64>,
    /// Pixel unit: per pixel (row-major) its min and max component bin, packed as
    /// `klo << 16 | khi` ([`HIST_BINS`] < 2¹⁶); the window search is O(N + K) over it.
    pub pixel_bins: Vec<u32>,
    /// Pixel luminance Y histogram on the same bins (for plots).
    pub luminance: Vec<u64>,
}

impl LogHistogram {
    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.component.len()
    }
    /// The pixel unit's `(klo, khi)` of pixel `i`.
    #[inline]
    pub fn pixel_bin_pair(&self, i: usize) -> (usize, usize) {
        let v = self.pixel_bins[i];
        ((v >> 16) as usize, (v & 0xffff) as usize)
    }
    /// Bin index of a value.
    #[inline]
    pub fn bin_of(&self, x: f64) -> usize {
        bin_of(
            x,
            self.lo,
            self.log2_lo,
            self.bin_width,
            self.component.len(),
        )
    }
    /// Value at the (lower) centre of bin `k`: `lo·2^(k·d)`.
    pub fn value_of_bin(&self, k: f64) -> f64 {
        self.lo * (k * self.bin_width).exp2()
    }
}

/// Bin of `x`: `clamp(floor((log2 max(x,lo) − log2 lo)/d + 0.5), 0, K−1)`.
#[inline]
pub fn bin_of(x: f64, lo: f64, log2_lo: f64, d: f64, bins: usize) -> usize {
    if !(x > lo) {
        return 0;
    }
    let k = ((x.log2() - log2_lo) / d + 0.5).floor();
    (k.max(0.0) as usize).min(bins - 1)
}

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

#[derive(Clone, Copy)]
struct Partial {
    max_y: f64,
    min_y: f64,
    min_c: f64,
    sum_y: f64,
    sum_hot: f64,
    n_hot: usize,
    sum_ln: f64,
    n_ln: usize,
    max_v: f64,
    emit: usize,
    max_c_ne: f64,
    max_y_ne: f64,
    n_ne: usize,
    /// Σ var_i over all pixels (variance channel), (cd/m²)².
    var_y: f64,
    /// Σ var_i over the pixels with 0 < Y < hot.
    var_hot: f64,
    /// Σ var_i/Y_i² over the pixels of the log average (Var(ln Y_i) to first order).
    var_ln: f64,
}

impl Partial {
    fn new() -> Self {
        Partial {
            max_y: 0.0,
            min_y: f64::INFINITY,
            min_c: f64::INFINITY,
            sum_y: 0.0,
            sum_hot: 0.0,
            n_hot: 0,
            sum_ln: 0.0,
            n_ln: 0,
            max_v: 0.0,
            emit: 0,
            max_c_ne: 0.0,
            max_y_ne: 0.0,
            n_ne: 0,
            var_y: 0.0,
            var_hot: 0.0,
            var_ln: 0.0,
        }
    }
    fn merge(&mut self, p: &Partial) {
        self.max_y = self.max_y.max(p.max_y);
        self.min_y = self.min_y.min(p.min_y);
        self.min_c = self.min_c.min(p.min_c);
        self.sum_y += p.sum_y;
        self.sum_hot += p.sum_hot;
        self.n_hot += p.n_hot;
        self.sum_ln += p.sum_ln;
        self.n_ln += p.n_ln;
        self.max_v = self.max_v.max(p.max_v);
        self.emit += p.emit;
        self.max_c_ne = self.max_c_ne.max(p.max_c_ne);
        self.max_y_ne = self.max_y_ne.max(p.max_y_ne);
        self.n_ne += p.n_ne;
        self.var_y += p.var_y;
        self.var_hot += p.var_hot;
        self.var_ln += p.var_ln;
    }
}

/// `max` without NaN handling (a single `maxss`; `f32::max`'s NaN rule costs a blend). NaN
/// never reaches it: non-finite pixels are rejected first.
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min` without NaN handling, see [`fmax`].
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// f64 [`fmax`].
#[inline(always)]
fn fmax64(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// f64 [`fmin`].
#[inline(always)]
fn fmin64(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

#[inline]
fn clamp0(v: f32) -> f32 {
    if v > 0.0 {
        v
    } else {
        0.0
    }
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
        let max_c = match max_component_checked(&img.rgb) {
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
        let (t, histogram) = fused_pass(&img.rgb, mask, var, hot, max_c);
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
        }
    }
}

/// Standard error of [`median`] given each value's standard error (first order: the
/// median moves with the middle reading; for an even count, the mean of the two middle
/// readings, SE `sqrt(se1² + se2²)/2`). `None` without errors or values.
pub fn median_std_error(values: &[f64], std_errors: Option<&[f64]>) -> Option<f64> {
    let se = std_errors?;
    if values.is_empty() || se.len() != values.len() || se.iter().any(|s| !(*s >= 0.0)) {
        return None;
    }
    let mut idx: Vec<usize> = (0..values.len()).collect();
    idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let n = idx.len();
    Some(if n % 2 == 1 {
        se[idx[n / 2]]
    } else {
        let (a, b) = (se[idx[n / 2 - 1]], se[idx[n / 2]]);
        (a * a + b * b).sqrt() / 2.0
    })
}

/// Largest channel value (negatives count as 0), or the index of the first non-finite
/// pixel. One bandwidth-bound pass; max and "any non-finite" are order-free.
fn max_component_checked(rgb: &[[f32; 3]]) -> std::result::Result<f64, usize> {
    let arch = pulp::Arch::new();
    let (m, bad) = rgb
        .par_chunks(CHUNK)
        .map(|ch| arch.dispatch(MaxAndFinite(ch.as_flattened())))
        .reduce(|| (0.0f32, false), |a, b| (fmax(a.0, b.0), a.1 | b.1));
    if bad {
        // Error path only: the exact first position.
        Err(rgb
            .par_iter()
            .position_first(|c| c.iter().any(|v| !v.is_finite()))
            .unwrap_or(0))
    } else {
        Ok(m as f64)
    }
}

/// The largest of some values (at least 0) and whether any is non-finite, in [`LANES`]
/// independent lanes, compiled for the widest vector ISA by pulp's dispatch. One running
/// maximum would be a chain of dependent `maxss`, three a pixel, which runs at a fraction of
/// the memory bandwidth (docs/performance.md).
struct MaxAndFinite<'a>(&'a [f32]);

/// Lanes of [`MaxAndFinite`] (one AVX-512 vector).
const LANES: usize = 16;

impl pulp::WithSimd for MaxAndFinite<'_> {
    type Output = (f32, bool);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> (f32, bool) {
        let (body, tail) = self.0.as_chunks::<LANES>();
        let mut top = [0.0f32; LANES];
        // x·0 is ±0 for a finite x and NaN for ±∞ or NaN, and NaN survives the sum.
        let mut nonfinite = [0.0f32; LANES];
        for c in body {
            for i in 0..LANES {
                top[i] = fmax(top[i], c[i]);
                nonfinite[i] += c[i] * 0.0;
            }
        }
        for &x in tail {
            top[0] = fmax(top[0], x);
            nonfinite[0] += x * 0.0;
        }
        let m = top.iter().fold(0.0f32, |a, &b| fmax(a, b));
        (m, nonfinite.iter().any(|&z| z != 0.0))
    }
}

/// log2 of the number of [`BinTable`] buckets per octave. A bucket (at most 2⁻⁹ relative
/// width) is narrower than a bin (2^0.005 − 1 ≈ 3.5·10⁻³ relative), so it holds at most
/// one bin boundary.
const BUCKET_BITS: u32 = 9;
/// f64 bits → bucket index: the exponent and the top [`BUCKET_BITS`] mantissa bits.
const BUCKET_SHIFT: u32 = 52 - BUCKET_BITS;

/// [`bin_of`] by table, identical to it for every input, instead of four f64 log2 a pixel
/// (three of them for the component bins) plus the guard-band test a fast log2 would need to
/// stay exact.
///
/// `bin_of` is a non-decreasing step function of x (log2, then monotone f64 operations), so
/// it is fixed by its boundaries: `thresholds[k − 1]` is the smallest f64 with bin ≥ k,
/// found by bisection on the f64 bit patterns (ordered like the values for x > 0) with
/// `bin_of` itself. A bucket of the f64 bit patterns stores the bin at its start and the
/// one boundary inside it (NaN if none): bin = `k0 + (x ≥ boundary)`. Building it takes 6000
/// bisections of 15 log2 each, in parallel; ~16 k buckets of 10 bytes.
pub struct BinTable {
    lo: f64,
    first_bucket: u64,
    k0: Vec<u16>,
    boundary: Vec<f64>,
}

impl BinTable {
    /// The table of `bin_of(·, lo, log2_lo, d, bins)` (`bins` ≤ 2¹⁶, lo > 0 normal).
    pub fn new(lo: f64, log2_lo: f64, d: f64, bins: usize) -> Self {
        assert!(bins <= 1 << 16 && lo > f64::MIN_POSITIVE && lo.is_finite());
        let bin = |x: f64| bin_of(x, lo, log2_lo, d, bins);
        let thresholds: Vec<f64> = (1..bins)
            .into_par_iter()
            .map(|k| {
                // Bracket the analytic boundary lo·2^((k − ½)d), widening if rounding put
                // it outside, then bisect to adjacent bit patterns a < b, bin(a) < k ≤ bin(b).
                let c = lo * ((k as f64 - 0.5) * d).exp2();
                let mut w = 1e-12;
                let (mut a, mut b) = (c * (1.0 - w), c * (1.0 + w));
                while bin(a) >= k {
                    w *= 16.0;
                    a = (c * (1.0 - w)).max(lo);
                }
                while bin(b) < k {
                    w *= 16.0;
                    b = c * (1.0 + w);
                }
                let (mut a, mut b) = (a.to_bits(), b.to_bits());
                while b - a > 1 {
                    let m = a + (b - a) / 2;
                    if bin(f64::from_bits(m)) >= k {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                f64::from_bits(b)
            })
            .collect();
        let first_bucket = lo.to_bits() >> BUCKET_SHIFT;
        // One bucket past the last boundary: from there on every x is in the top bin.
        let last_bucket = thresholds
            .last()
            .map_or(first_bucket, |t| t.to_bits() >> BUCKET_SHIFT)
            + 1;
        let n = (last_bucket - first_bucket + 1) as usize;
        let (mut k0, mut boundary) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut j = 0; // boundaries ≤ the current bucket's start
        for bucket in first_bucket..=last_bucket {
            let start = f64::from_bits(bucket << BUCKET_SHIFT);
            let end = f64::from_bits((bucket + 1) << BUCKET_SHIFT);
            while j < thresholds.len() && thresholds[j] <= start {
                j += 1;
            }
            k0.push(j as u16);
            let inside = thresholds.get(j).filter(|&&t| t < end);
            assert!(
                thresholds.get(j + 1).is_none_or(|&t| t >= end),
                "two bin boundaries in one bucket"
            );
            // NaN: `x ≥ NaN` is false for every x, ∞ included.
            boundary.push(inside.copied().unwrap_or(f64::NAN));
        }
        BinTable {
            lo,
            first_bucket,
            k0,
            boundary,
        }
    }

    /// The bin of `x` (any f64; NaN and x ≤ lo: 0).
    #[inline(always)]
    pub fn bin(&self, x: f64) -> usize {
        if x > self.lo {
            // x > lo, so its bucket is at or after lo's.
            let i = ((x.to_bits() >> BUCKET_SHIFT) - self.first_bucket)
                .min(self.k0.len() as u64 - 1) as usize;
            self.k0[i] as usize + (x >= self.boundary[i]) as usize
        } else {
            0
        }
    }
}

/// Per-thread state of the fused pass: float partials by chunk index (summed in index
/// order afterwards), and the integer histograms (order-free).
struct Acc {
    partials: Vec<(usize, Partial)>,
    hc: Vec<u64>,
    hy: Vec<u64>,
}

/// One pass over the pixels for every statistic and the histogram, given the top value.
fn fused_pass(
    rgb: &[[f32; 3]],
    mask: Option<&[f32]>,
    var: Option<&[f32]>,
    hot: f64,
    top: f64,
) -> (Partial, LogHistogram) {
    let top = if top > 0.0 { top } else { 1.0 };
    let lo = top * (-HIST_OCTAVES).exp2();
    let log2_lo = lo.log2();
    let d = HIST_BIN_WIDTH;
    let k = HIST_BINS;
    let table = BinTable::new(lo, log2_lo, d, k);
    let new_acc = || Acc {
        partials: Vec::new(),
        hc: vec![0u64; 3 * k],
        hy: vec![0u64; k],
    };
    // The pixel unit's (klo, khi) per pixel, packed: a dense O(N) store, not a hash-map
    // insert per pixel.
    let mut pixel_bins = vec![0u32; rgb.len()];
    let acc = rgb
        .par_chunks(CHUNK)
        .zip(pixel_bins.par_chunks_mut(CHUNK))
        .enumerate()
        .fold(new_acc, |mut a, (ci, (chunk, keys))| {
            let mut p = Partial::new();
            let range = ci * CHUNK..ci * CHUNK + chunk.len();
            // Zeros stand in for a missing variance channel or mask (the outputs that
            // depend on them are dropped then), so the loop zips slices: no per-pixel
            // Option test or bounds check.
            static ZEROS: [f32; CHUNK] = [0.0; CHUNK];
            let vars = var.map_or(&ZEROS[..chunk.len()], |v| &v[range.clone()]);
            let emitter = mask.map_or(&ZEROS[..chunk.len()], |m| &m[range]);
            // ln Y first, for a block of pixels: one pixel's log2 is a dependent chain of a
            // division and six multiply-adds, which in the fused loop below would leave the
            // next pixel's work waiting on a CPU with a small scheduler (Zen 1,
            // docs/performance.md). Apart, consecutive pixels' chains overlap.
            // The same function on the same Y, used in the same order: the same sums.
            let blocks = chunk
                .chunks(LN_BLOCK)
                .zip(keys.chunks_mut(LN_BLOCK))
                .zip(vars.chunks(LN_BLOCK).zip(emitter.chunks(LN_BLOCK)));
            for ((chunk, keys), (vars, emitter)) in blocks {
                let mut ln_y = [0.0f64; LN_BLOCK];
                for (c, l) in chunk.iter().zip(ln_y.iter_mut()) {
                    let y = luminance_f64([clamp0(c[0]), clamp0(c[1]), clamp0(c[2])]);
                    *l = fastmath::log2(y) * std::f64::consts::LN_2;
                }
                let pixels = chunk
                    .iter()
                    .zip(keys.iter_mut())
                    .zip(vars.iter().zip(emitter))
                    .zip(&ln_y);
                for (((c, key), (&vi, &em)), &ln_y) in pixels {
                    let c = [clamp0(c[0]), clamp0(c[1]), clamp0(c[2])];
                    let y = luminance_f64(c);
                    let mc = fmax(fmax(c[0], c[1]), c[2]) as f64;
                    p.max_y = fmax64(p.max_y, y);
                    let vi = clamp0(vi) as f64;
                    p.var_y += vi;
                    if y > 0.0 {
                        p.min_y = fmin64(p.min_y, y);
                        if y < hot {
                            p.sum_hot += y;
                            p.n_hot += 1;
                            p.var_hot += vi;
                        }
                    }
                    // Compare-selects, not a branch per channel.
                    let nz = |v: f32| if v > 0.0 { v } else { f32::INFINITY };
                    p.min_c = fmin64(p.min_c, fmin(fmin(nz(c[0]), nz(c[1])), nz(c[2])) as f64);
                    p.sum_y += y;
                    if y > LOG_AVERAGE_MIN_CD_M2 {
                        p.sum_ln += ln_y;
                        p.n_ln += 1;
                        p.var_ln += vi / (y * y);
                    }
                    // V ≤ 7.19·Y for non-negative Rec.709 RGB ((Y+Z)/X is largest, 5.67, for
                    // pure blue), so a pixel with 8·Y ≤ max V cannot raise the maximum: skip
                    // its division (the maximum is unchanged).
                    if 8.0 * y > p.max_v {
                        p.max_v = fmax64(p.max_v, scotopic_luminance(c));
                    }
                    if em > EMITTER_FRACTION_THRESHOLD {
                        p.emit += 1;
                    } else {
                        p.n_ne += 1;
                        p.max_c_ne = fmax64(p.max_c_ne, mc);
                        p.max_y_ne = fmax64(p.max_y_ne, y);
                    }
                    // Written out: `c.map(..)` compiles to an out-of-line call with a
                    // Vec-backed drop guard.
                    let b = [
                        table.bin(c[0] as f64),
                        table.bin(c[1] as f64),
                        table.bin(c[2] as f64),
                    ];
                    // One histogram per channel: a grey pixel's three channels share a bin, and
                    // three increments of one counter wait on each other through memory.
                    a.hc[b[0]] += 1;
                    a.hc[k + b[1]] += 1;
                    a.hc[2 * k + b[2]] += 1;
                    a.hy[table.bin(y)] += 1;
                    let klo = b[0].min(b[1]).min(b[2]) as u32;
                    let khi = b[0].max(b[1]).max(b[2]) as u32;
                    *key = klo << 16 | khi;
                }
            }
            a.partials.push((ci, p));
            a
        })
        .reduce(new_acc, |mut a, b| {
            a.partials.extend(b.partials);
            for (x, y) in a.hc.iter_mut().zip(&b.hc) {
                *x += y;
            }
            for (x, y) in a.hy.iter_mut().zip(&b.hy) {
                *x += y;
            }
            a
        });
    let Acc {
        mut partials,
        hc,
        hy,
    } = acc;
    let component: Vec<u64> = (0..k).map(|i| hc[i] + hc[k + i] + hc[2 * k + i]).collect();
    partials.sort_unstable_by_key(|(i, _)| *i);
    let mut t = Partial::new();
    for (_, p) in &partials {
        t.merge(p);
    }
    (
        t,
        LogHistogram {
            lo,
            log2_lo,
            bin_width: d,
            component,
            pixel_bins,
            luminance: hy,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane-parallel maximum equals a plain one, and every non-finite value is caught
    /// wherever it sits (in the vector body, in a chunk's short tail, in the last chunk),
    /// with the exact first pixel reported.
    #[test]
    fn max_component_and_nonfinite_pixels() {
        let n = 2 * CHUNK + 7; // the last chunk's 21 values leave a 5-value tail
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let v = ((i * 7919) % 1013) as f32 * 0.37 - 40.0;
                [v, -v, 0.5 * v]
            })
            .collect();
        let plain = rgb.iter().flatten().fold(0.0f32, |a, &b| a.max(b));
        assert_eq!(max_component_checked(&rgb), Ok(plain as f64));
        assert_eq!(max_component_checked(&[[-1.0, -2.0, -0.0]]), Ok(0.0));
        let first_bad = |rgb: &[[f32; 3]]| max_component_checked(rgb).err();
        for at in [0, 5, CHUNK - 1, CHUNK, n - 2, n - 1] {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                for channel in 0..3 {
                    let mut img = RadianceImage::new(n, 1);
                    img.rgb.clone_from(&rgb);
                    img.rgb[at][channel] = bad;
                    assert_eq!(first_bad(&img.rgb), Some(at), "{bad} at {at}.{channel}");
                    // A second one later does not change which pixel is reported.
                    img.rgb[n - 1][2 - channel] = f32::NAN;
                    assert_eq!(first_bad(&img.rgb), Some(at), "{bad} at {at}.{channel}");
                    let err = ImageStats::from_image(&img).unwrap_err().to_string();
                    assert!(
                        err.contains(&format!("pixel ({at}, 0) is not finite")),
                        "{err}"
                    );
                }
            }
        }
    }

    /// The bin table equals the reference on random values and on values a few ulps
    /// either side of every bin boundary (f32 components and f64 luminances), for several tops.
    #[test]
    fn bin_table_equals_bin_of() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for &top in &[1.0f64, 3.7, 1234.5, 1.7e-3, 65504.0, 2.0f64.powi(20), 3e38] {
            let lo = top * (-HIST_OCTAVES).exp2();
            let l2 = lo.log2();
            let (d, k) = (HIST_BIN_WIDTH, HIST_BINS);
            let t = BinTable::new(lo, l2, d, k);
            for _ in 0..200_000 {
                let x = top * (-32.0 * rnd()).exp2() * 1.001;
                for x in [x, x as f32 as f64] {
                    assert_eq!(t.bin(x), bin_of(x, lo, l2, d, k), "x = {x:e}");
                }
            }
            for x in [0.0, -1.0, lo, f64::NAN, f64::INFINITY, f64::MAX] {
                assert_eq!(t.bin(x), bin_of(x, lo, l2, d, k), "x = {x:e}");
            }
            for b in 0..k {
                let edge = lo * ((b as f64 - 0.5) * d).exp2();
                let (mut v32, mut v64) = (edge as f32, edge);
                for _ in 0..4 {
                    v32 = f32::from_bits(v32.to_bits().saturating_sub(1));
                    v64 = f64::from_bits(v64.to_bits().saturating_sub(1));
                }
                for _ in 0..9 {
                    for x in [v32 as f64, v64] {
                        assert_eq!(t.bin(x), bin_of(x, lo, l2, d, k), "x = {x:e}");
                    }
                    v32 = f32::from_bits(v32.to_bits() + 1);
                    v64 = f64::from_bits(v64.to_bits() + 1);
                }
            }
        }
    }

    /// The fused pass's order-free outputs (extrema, histograms, pixel bins, counts) equal
    /// a plain per-pixel reference with `bin_of` and `scotopic_luminance`, with and without
    /// a mask, on pixels over 12 decades with zeros, negatives and single-channel colours.
    #[test]
    fn fused_pass_matches_reference() {
        let mut rnd = crate::tonemap::test_uniforms(0x2545_f491_4f6c_dd1d);
        let n = 3 * CHUNK + 123;
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|_| {
                let l = 10f64.powf(-6.0 + 12.0 * rnd());
                [0, 1, 2].map(|_| match (rnd() * 10.0) as u32 {
                    0 => 0.0,
                    1 => -1.0,
                    _ => (l * rnd()) as f32,
                })
            })
            .collect();
        // The largest V after a brighter grey: pure blue at 0.45 of the grey's Y has
        // V = 7.19·Y_blue, above the grey's V = 2.57·Y_grey, so a skip bound below 5.7 fails.
        let mut rgb = rgb;
        rgb[n - 2] = [2e6; 3];
        rgb[n - 1] = [0.0, 0.0, (0.45 * 2e6 / crate::color::LUMA[2]) as f32];
        let mask: Vec<f32> = (0..n).map(|i| (i % 7 == 0) as u32 as f32).collect();
        let top = rgb.iter().flatten().fold(0.0f32, |m, &v| m.max(v)) as f64;
        for m in [None, Some(&mask[..])] {
            let (t, h) = fused_pass(&rgb, m, None, DEFAULT_HOT_CD_M2, top);
            // The log sum in the pass's own order (pixels in a chunk, then chunks), so the
            // ln Y computed ahead of the rest must give the same bits.
            let mut sum_ln = 0.0f64;
            for chunk in rgb.chunks(CHUNK) {
                let mut s = 0.0f64;
                for c in chunk {
                    let y = luminance_f64(c.map(clamp0));
                    if y > LOG_AVERAGE_MIN_CD_M2 {
                        s += fastmath::log2(y) * std::f64::consts::LN_2;
                    }
                }
                sum_ln += s;
            }
            assert_eq!(t.sum_ln.to_bits(), sum_ln.to_bits(), "sum of ln Y");
            let (lo, l2) = (h.lo, h.log2_lo);
            let bin = |x: f64| bin_of(x, lo, l2, HIST_BIN_WIDTH, HIST_BINS);
            let (mut hc, mut hy) = (vec![0u64; HIST_BINS], vec![0u64; HIST_BINS]);
            let (mut max_v, mut min_c, mut max_c_ne, mut emit) = (0.0f64, f64::INFINITY, 0.0, 0);
            for (i, c) in rgb.iter().enumerate() {
                let c = c.map(|v| v.max(0.0));
                let b = c.map(|v| bin(v as f64));
                b.iter().for_each(|&k| hc[k] += 1);
                hy[bin(luminance_f64(c))] += 1;
                let (klo, khi) = (*b.iter().min().unwrap(), *b.iter().max().unwrap());
                assert_eq!(h.pixel_bin_pair(i), (klo, khi));
                max_v = max_v.max(scotopic_luminance(c));
                for v in c.iter().filter(|v| **v > 0.0) {
                    min_c = min_c.min(*v as f64);
                }
                if m.is_some_and(|m| m[i] > EMITTER_FRACTION_THRESHOLD) {
                    emit += 1;
                } else {
                    max_c_ne = c.iter().fold(max_c_ne, |a: f64, &v| a.max(v as f64));
                }
            }
            assert_eq!(h.component, hc);
            assert_eq!(h.luminance, hy);
            assert_eq!((t.max_v, t.min_c, t.emit), (max_v, min_c, emit));
            assert_eq!(t.max_c_ne, max_c_ne);
        }
    }

    #[test]
    fn median_standard_error() {
        assert_eq!(
            median_std_error(&[3.0, 1.0, 2.0], Some(&[0.3, 0.1, 0.2])),
            Some(0.2)
        );
        let se = median_std_error(&[4.0, 1.0, 3.0, 2.0], Some(&[0.4, 0.1, 0.3, 0.2])).unwrap();
        assert!((se - (0.2f64.powi(2) + 0.3f64.powi(2)).sqrt() / 2.0).abs() < 1e-15);
        assert_eq!(median_std_error(&[1.0], None), None);
    }
}
