//! The survey's global tone mapping operators, renderer-independent.
//!
//! Pipeline (Radiance `tonemap.h` shape): [`ImageStats::from_image`] once per image →
//! [`ToneMapper::prepare`] per operator (pure function of the statistics and the
//! [`Display`]: derives the scalefactor / curve parameters) → [`Prepared::apply`] (the
//! exact formula per pixel, parallel over rows) → linear display values n ∈ [0, 1] →
//! [`Display::encode`] as a separate last step (e.g. [`crate::image::png::write_srgb8`]).
//!
//! docs/operators.md gives each operator's formulas as implemented here, its defaults and
//! references, and the test vectors `tests/it/tonemap_vectors.rs` checks.

use crate::image::RadianceImage;
use crate::{Error, Result};
use kernels::{OneStage, TwoStage};
use serde::Serialize;

pub mod display;
pub mod fastmath;
mod kernels;
pub mod ops;
mod registry;
mod select;
pub mod stats;

pub use display::{Display, Encoding};
pub use registry::{by_name, Params, ALL_OPERATOR_NAMES};
pub use stats::{ImageStats, LogHistogram, StatsOptions};

/// How a curve on luminance is applied to colour (docs/operators.md, "Colour modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColourMode {
    /// One scalar per image times RGB (linear operators; identical to per-channel for them).
    Scale,
    /// Curve on Y, `C_out = C·Y_d/Y` (0 where Y = 0).
    Ratio,
    /// Curve on R, G, B separately.
    Channel,
    /// Ferwerda 1996's own formula: photopic term per channel plus an achromatic scotopic term.
    Ferwerda,
}

impl ColourMode {
    /// Parse `scale|ratio|channel`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "scale" => Ok(ColourMode::Scale),
            "ratio" => Ok(ColourMode::Ratio),
            "channel" => Ok(ColourMode::Channel),
            _ => Err(Error::Config(format!(
                "unknown colour mode {s:?}; valid: scale, ratio, channel"
            ))),
        }
    }
    /// Lower-case name.
    pub fn as_str(&self) -> &'static str {
        match self {
            ColourMode::Scale => "scale",
            ColourMode::Ratio => "ratio",
            ColourMode::Channel => "channel",
            ColourMode::Ferwerda => "ferwerda",
        }
    }
}

/// A global curve x ↦ n (x a luminance or channel value in the image's units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curve {
    /// `n = scale · clamp(x, lo, hi)^exponent + offset`: every linear operator, the
    /// interactive and min-info-loss windows, and both Tumblin–Rushmeier power laws.
    Power {
        /// Lower clip (0: none).
        lo: f64,
        /// Upper clip (∞: none).
        hi: f64,
        /// Multiplier.
        scale: f64,
        /// Exponent (1: linear, no `powf`).
        exponent: f64,
        /// Additive offset.
        offset: f64,
    },
    /// Schlick 1994: `n = p t/((p−1)t + 1)`, t = x/lmax; non-uniform:
    /// `p(x) = p·(1 − k + k·x/sqrt(lmin·lmax))`.
    Schlick {
        /// p ≥ 1.
        p: f64,
        /// Lmax.
        lmax: f64,
        /// Non-uniform k (0: uniform).
        k: f64,
        /// sqrt(Lmin·Lmax) of the non-uniform variant.
        geo_mean: f64,
    },
    /// `n = 1 − exp(−x/lave)`.
    Exponential {
        /// The reference (average) value.
        lave: f64,
    },
    /// Ferwerda 1996: `n_c = (mp·C_c + k·ms·V)/Ldmax` (colour mode [`ColourMode::Ferwerda`]).
    Ferwerda {
        /// Photopic multiplier.
        mp: f64,
        /// Scotopic multiplier.
        ms: f64,
        /// Mesopic factor.
        k: f64,
        /// Display maximum, cd/m².
        ldmax: f64,
    },
}

impl Curve {
    /// A pure linear scale `n = k·x`.
    pub fn linear(k: f64) -> Self {
        Curve::Power {
            lo: 0.0,
            hi: f64::INFINITY,
            scale: k,
            exponent: 1.0,
            offset: 0.0,
        }
    }

    /// Is the curve a single scalar times x (valid for [`ColourMode::Scale`])?
    pub fn is_linear(&self) -> bool {
        matches!(*self, Curve::Power { lo, hi, exponent, offset, .. } if lo == 0.0 && hi == f64::INFINITY && exponent == 1.0 && offset == 0.0)
    }

    /// The unclipped curve value at x ≥ 0 (for Ferwerda: a grey pixel of luminance x).
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        match *self {
            Curve::Power {
                lo,
                hi,
                scale,
                exponent,
                offset,
            } => {
                let c = x.max(lo).min(hi);
                let c = if exponent == 1.0 { c } else { c.powf(exponent) };
                scale * c + offset
            }
            Curve::Schlick {
                p,
                lmax,
                k,
                geo_mean,
            } => {
                let p = if k == 0.0 {
                    p
                } else {
                    p * (1.0 - k + k * x / geo_mean)
                };
                let t = x / lmax;
                p * t / ((p - 1.0) * t + 1.0)
            }
            Curve::Exponential { lave } => 1.0 - (-x / lave).exp(),
            Curve::Ferwerda { mp, ms, k, ldmax } => {
                let v = crate::color::grey_scotopic_ratio() * x;
                (mp * x + k * ms * v) / ldmax
            }
        }
    }
}

/// One derived value with its unit and, where a first-order estimate exists, its
/// Monte Carlo standard error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derived {
    /// Name (`p`, `s`, `e`, `A`, `B`, `sf`, `m`, `mp`, `ms`, `k`, …).
    pub name: String,
    /// Value.
    pub value: f64,
    /// Unit (`cd/m²`, `1/(cd/m²)`, `lux`, `1` for dimensionless, …).
    pub unit: String,
    /// Standard error in the same unit, by the delta method from the image's per-pixel
    /// variance channel or the diffusors' standard errors. `None` when the input has no
    /// variance information, when the value is a user-given constant, or when it rests on
    /// a maximum/minimum/histogram window (linear-max, schlick94's p, min-info-loss's
    /// interval, Ferwerda's ½-max adaptation), which has no delta-method estimate; the
    /// `stability` command measures their seed-to-seed spread instead.
    pub std_error: Option<f64>,
}

/// The unit of a derived value that is a yes/no flag (value 1 or 0).
pub const FLAG_UNIT: &str = "yes/no";

impl Derived {
    /// A derived value without a standard error.
    pub fn new(name: &str, value: f64, unit: &str) -> Self {
        Derived {
            name: name.into(),
            value,
            unit: unit.into(),
            std_error: None,
        }
    }
    /// The value in words for people: a yes/no flag (unit `yes/no`) as `yes` or `no`, a
    /// count (bins, pixels, components) as an integer, anything else with 6 decimals.
    pub fn value_text(&self) -> String {
        match self.unit.as_str() {
            FLAG_UNIT => if self.value != 0.0 { "yes" } else { "no" }.into(),
            "bins" | "pixels" | "components" if self.value.fract() == 0.0 => {
                format!("{:.0}", self.value)
            }
            _ => format!("{:.6}", self.value),
        }
    }
    /// A derived value with a standard error.
    pub fn with_se(name: &str, value: f64, unit: &str, std_error: Option<f64>) -> Self {
        Derived {
            std_error: std_error.filter(|s| s.is_finite()),
            ..Derived::new(name, value, unit)
        }
    }
}

/// First-order (delta-method) standard error of `f(x)` given SE(x):
/// `|f'(x)|·SE(x)`, f' by a central difference with step 10⁻⁶·x (x > 0).
pub fn delta_se(x: f64, se_x: Option<f64>, f: impl Fn(f64) -> f64) -> Option<f64> {
    let se = se_x?;
    if !(x > 0.0 && se.is_finite()) {
        return None;
    }
    let h = 1e-6 * x;
    let df = (f(x + h) - f(x - h)) / (2.0 * h);
    Some((df * se).abs()).filter(|v| v.is_finite())
}

/// The per-operator report for the renderer's JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct OperatorReport {
    /// Operator name (one of [`ALL_OPERATOR_NAMES`]).
    pub name: String,
    /// Colour mode used.
    pub colour_mode: ColourMode,
    /// The operator's parameters (after defaults).
    pub params: serde_json::Value,
    /// Derived values with units.
    pub derived: Vec<Derived>,
    /// Fraction of pixels with at least one channel clipped (above 1, or below a window).
    pub clipped_fraction: f64,
}

impl OperatorReport {
    /// A derived value by name.
    pub fn derived(&self, name: &str) -> Option<f64> {
        find_derived(&self.derived, name).map(|d| d.value)
    }
}

/// The derived value named `name`, if the operator derived one.
fn find_derived<'a>(derived: &'a [Derived], name: &str) -> Option<&'a Derived> {
    derived.iter().find(|d| d.name == name)
}

/// A prepared global mapping: the curve plus what was derived.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Operator name.
    pub name: String,
    /// Colour mode.
    pub colour_mode: ColourMode,
    /// The operator's parameters.
    pub params: serde_json::Value,
    /// Derived values.
    pub derived: Vec<Derived>,
    /// The curve.
    pub curve: Curve,
    /// Optional spatial pre-step: Gaussian blur σ in pixels (Ferwerda acuity).
    pub blur_sigma_px: Option<f64>,
}

/// The mapped image: linear display values and the report.
#[derive(Debug, Clone)]
pub struct Mapped {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Linear display values n ∈ [0, 1] per channel (not encoded).
    pub display_linear: Vec<[f32; 3]>,
    /// The report (with the clipped fraction).
    pub report: OperatorReport,
}

#[inline]
fn clip01(v: f64) -> f32 {
    if v > 0.0 {
        (v.min(1.0)) as f32
    } else {
        0.0
    }
}

impl Prepared {
    /// Operator `op`'s mapping by `curve` in `colour_mode`, once the mode is checked to suit
    /// the curve; its parameters and derived values follow with [`Self::with`].
    pub(crate) fn checked(op: &'static str, colour_mode: ColourMode, curve: Curve) -> Result<Self> {
        check_colour_mode(op, colour_mode, &curve)?;
        Ok(Prepared {
            name: op.into(),
            colour_mode,
            params: serde_json::Value::Null,
            derived: Vec::new(),
            curve,
            blur_sigma_px: None,
        })
    }

    /// The same mapping with the operator's parameters and derived values.
    pub(crate) fn with(self, params: serde_json::Value, derived: Vec<Derived>) -> Self {
        Prepared {
            params,
            derived,
            ..self
        }
    }

    /// A derived value by name.
    pub fn derived(&self, name: &str) -> Option<f64> {
        find_derived(&self.derived, name).map(|d| d.value)
    }

    /// A derived value's standard error by name (`None`: unknown or not estimable).
    pub fn derived_std_error(&self, name: &str) -> Option<f64> {
        find_derived(&self.derived, name).and_then(|d| d.std_error)
    }

    /// Map one pixel to clipped linear n; the bool says whether something clipped.
    #[inline]
    pub fn map_pixel(&self, c: [f32; 3]) -> ([f32; 3], bool) {
        match self.curve {
            Curve::Ferwerda { mp, ms, k, ldmax } => map_ferwerda(mp, ms, k, ldmax, c),
            curve => map_generic(self.colour_mode, &|x| curve.eval(x), window_lo(&curve), c),
        }
    }

    /// Apply to an image (the blur pre-step, if any, then the curve per pixel).
    pub fn apply(&self, img: &RadianceImage) -> Result<Mapped> {
        self.apply_rgb(img.width, img.height, &img.rgb)
    }

    /// Apply to a raw RGB buffer, row-major.
    pub fn apply_rgb(&self, width: usize, height: usize, rgb: &[[f32; 3]]) -> Result<Mapped> {
        let mut out = Vec::new();
        let report = self.apply_rgb_into(width, height, rgb, &mut out)?;
        Ok(Mapped {
            width,
            height,
            display_linear: out,
            report,
        })
    }

    /// Apply to an image, writing the linear display values into `out` (resized to the
    /// pixel count; its allocation is reused, so mapping many operators or frames costs no
    /// allocation or page faults after the first). Returns the report.
    pub fn apply_into(
        &self,
        img: &RadianceImage,
        out: &mut Vec<[f32; 3]>,
    ) -> Result<OperatorReport> {
        self.apply_rgb_into(img.width, img.height, &img.rgb, out)
    }

    /// [`Self::apply_into`] on a raw RGB buffer, row-major.
    pub fn apply_rgb_into(
        &self,
        width: usize,
        height: usize,
        rgb: &[[f32; 3]],
        out: &mut Vec<[f32; 3]>,
    ) -> Result<OperatorReport> {
        if rgb.len() != width * height || width == 0 {
            return Err(Error::Config(format!(
                "buffer has {} pixels, expected {width}×{height}",
                rgb.len()
            )));
        }
        let blurred;
        let src = match self.blur_sigma_px {
            Some(s) if s > 0.0 => {
                blurred = ops::ferwerda96::gaussian_blur(width, height, rgb, s);
                &blurred[..]
            }
            _ => rgb,
        };
        // Every element is overwritten below; resize only touches new elements.
        out.resize(rgb.len(), [0.0; 3]);
        // Dispatch on the curve and the colour mode once; each pixel loop is monomorphic
        // f32 (kernels.rs: why, and the accuracy against the f64 `map_pixel`).
        let out = &mut out[..];
        // A guard below, not a float literal in a pattern: it reads as the comparison it is.
        #[allow(clippy::redundant_guards)]
        let clipped = match self.curve {
            Curve::Ferwerda { mp, ms, k, ldmax } => {
                kernels::ferwerda(out, src, (mp / ldmax) as f32, (k * ms / ldmax) as f32)
            }
            Curve::Power {
                lo,
                hi,
                scale,
                exponent,
                offset,
            } if exponent == 1.0 => {
                let (l, h, s, o) = (lo as f32, hi as f32, scale as f32, offset as f32);
                self.run(
                    out,
                    src,
                    lo,
                    OneStage(move |x: f32, _| s * select::clamp_sel(x, l, h) + o),
                )
            }
            Curve::Power {
                lo,
                hi,
                scale,
                exponent,
                offset,
            } => {
                let (l, h, r, o) = (lo as f32, hi as f32, exponent as f32, offset as f32);
                // scale·x^r = 2^(r·log2 x + log2 scale): near n ≈ 1 the exponent is ≈ 0, so
                // its f32 rounding costs nothing there; x ≤ 0 (or subnormal) maps to 0^r = 0.
                let ls = (scale.abs().log2()) as f32;
                // log2 in the first loop, exp2 in the second (kernels::Stages: why).
                let exponent =
                    move |c: f32, fused| fastmath::madd(fused, r, fastmath::log2_f32(c, fused), ls);
                let pow = move |c: f32, t: f32, fused| {
                    let p = fastmath::exp2_f32(t, fused);
                    if c >= f32::MIN_POSITIVE {
                        p
                    } else {
                        0.0
                    }
                };
                // The kernels pass x ≥ 0, so without a window the clamp is the identity
                // (both Tumblin–Rushmeier power laws): skip its two compare-selects. The
                // sign is a branch outside the loop, not a multiply by ±1 inside it.
                let clamp = move |x: f32| select::clamp_sel(x, l, h);
                match (lo == 0.0 && hi == f64::INFINITY, scale > 0.0) {
                    (true, true) => self.run(
                        out,
                        src,
                        lo,
                        TwoStage(exponent, move |x, t, fu| pow(x, t, fu) + o),
                    ),
                    (true, false) => self.run(
                        out,
                        src,
                        lo,
                        TwoStage(exponent, move |x, t, fu| o - pow(x, t, fu)),
                    ),
                    (false, true) => self.run(
                        out,
                        src,
                        lo,
                        TwoStage(
                            move |x, fu| exponent(clamp(x), fu),
                            move |x, t, fu| pow(clamp(x), t, fu) + o,
                        ),
                    ),
                    (false, false) => self.run(
                        out,
                        src,
                        lo,
                        TwoStage(
                            move |x, fu| exponent(clamp(x), fu),
                            move |x, t, fu| o - pow(clamp(x), t, fu),
                        ),
                    ),
                }
            }
            Curve::Exponential { lave } => {
                let k = (-std::f64::consts::LOG2_E / lave) as f32;
                self.run(
                    out,
                    src,
                    0.0,
                    OneStage(move |x: f32, fused| 1.0 - fastmath::exp2_f32(k * x, fused)),
                )
            }
            Curve::Schlick {
                p,
                lmax,
                k,
                geo_mean,
            } => {
                // k = 0: uniform (geo_mean may be 0 then; 0·∞ must not make NaN).
                let ig = if k == 0.0 {
                    0.0
                } else {
                    (1.0 / geo_mean) as f32
                };
                let (p, il, k) = (p as f32, (1.0 / lmax) as f32, k as f32);
                self.run(
                    out,
                    src,
                    0.0,
                    OneStage(move |x: f32, _| {
                        let p = p * (1.0 - k + k * x * ig);
                        let t = x * il;
                        p * t / ((p - 1.0) * t + 1.0)
                    }),
                )
            }
        };
        Ok(self.report(clipped as f64 / rgb.len() as f64))
    }

    /// A curve `f` on luminance or per channel, as the colour mode says (`lo` > 0: the
    /// window's lower clip, which counts as clipping).
    fn run<F: kernels::Stages>(
        &self,
        out: &mut [[f32; 3]],
        src: &[[f32; 3]],
        lo: f64,
        f: F,
    ) -> usize {
        let lo = kernels::f32_at_least(lo);
        match self.colour_mode {
            ColourMode::Ratio => kernels::ratio(out, src, f, lo),
            _ => kernels::channel(out, src, f, lo),
        }
    }

    /// The report with a given clipped fraction.
    pub fn report(&self, clipped_fraction: f64) -> OperatorReport {
        OperatorReport {
            name: self.name.clone(),
            colour_mode: self.colour_mode,
            params: self.params.clone(),
            derived: self.derived.clone(),
            clipped_fraction,
        }
    }
}

#[inline]
fn window_lo(curve: &Curve) -> f64 {
    match *curve {
        Curve::Power { lo, .. } => lo,
        _ => 0.0,
    }
}

/// Ferwerda's own colour formula `n_c = (mp·C_c + k·ms·V)/Ldmax`.
#[inline(always)]
fn map_ferwerda(mp: f64, ms: f64, k: f64, ldmax: f64, c: [f32; 3]) -> ([f32; 3], bool) {
    let c = [c[0].max(0.0), c[1].max(0.0), c[2].max(0.0)];
    let sc = k * ms * crate::color::scotopic_luminance(c);
    let mut out = [0.0f32; 3];
    let mut clipped = false;
    for i in 0..3 {
        let v = (mp * c[i] as f64 + sc) / ldmax;
        clipped |= v > 1.0;
        out[i] = clip01(v);
    }
    (out, clipped)
}

/// A curve applied in ratio mode (on Y) or per channel; `lo` > 0 marks a clipping window.
#[inline(always)]
fn map_generic<F: Fn(f64) -> f64>(
    mode: ColourMode,
    f: &F,
    lo: f64,
    c: [f32; 3],
) -> ([f32; 3], bool) {
    let c = [c[0].max(0.0), c[1].max(0.0), c[2].max(0.0)];
    let mut out = [0.0f32; 3];
    if mode == ColourMode::Ratio {
        let y = crate::color::luminance_f64(c);
        if y <= 0.0 {
            return (out, false);
        }
        let g = f(y) / y;
        let mut clipped = lo > 0.0 && y < lo;
        for i in 0..3 {
            let v = c[i] as f64 * g;
            clipped |= v > 1.0;
            out[i] = clip01(v);
        }
        (out, clipped)
    } else {
        let mut clipped = false;
        for i in 0..3 {
            let x = c[i] as f64;
            let v = f(x);
            clipped |= v > 1.0 || (lo > 0.0 && x < lo);
            out[i] = clip01(v);
        }
        (out, clipped)
    }
}

/// What an operator's formulas need of their input beyond a non-black image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Requires {
    /// Absolute units (cd/m²): the operator models the eye's response to real luminances.
    pub absolute_units: bool,
    /// A valid [`Display`]: the operator reads the display's luminance or contrast.
    pub valid_display: bool,
}

impl Requires {
    /// Nothing beyond a non-black image.
    pub const NOTHING: Requires = Requires {
        absolute_units: false,
        valid_display: false,
    };
    /// A valid display.
    pub const DISPLAY: Requires = Requires {
        absolute_units: false,
        valid_display: true,
    };
    /// Absolute units and a valid display (the psychophysical operators).
    pub const ABSOLUTE_UNITS_AND_DISPLAY: Requires = Requires {
        absolute_units: true,
        valid_display: true,
    };
}

/// A global tone mapping operator.
pub trait ToneMapper: Send + Sync {
    /// The operator's name (one of [`ALL_OPERATOR_NAMES`]).
    fn name(&self) -> &'static str;
    /// What the operator needs of the image and the display ([`Self::prepare`] checks it).
    fn requires(&self) -> Requires {
        Requires::NOTHING
    }
    /// Derive the curve from the statistics and the display, whose [`Self::requires`] hold;
    /// errors for invalid parameters. Callers use [`Self::prepare`].
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared>;
    /// Check the operator's requirements, then derive its curve. The one place the
    /// preconditions are checked, in the same order for every operator; not overridden.
    fn prepare(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        stats.require_nonblack()?;
        let requires = self.requires();
        if requires.absolute_units {
            stats.require_absolute(self.name())?;
        }
        if requires.valid_display {
            display.validate()?;
        }
        self.derive(stats, display)
    }
}

/// Common check: a colour mode allowed for a curve.
fn check_colour_mode(op: &str, mode: ColourMode, curve: &Curve) -> Result<()> {
    match mode {
        ColourMode::Scale if !curve.is_linear() => Err(Error::Config(format!(
            "{op}: colour mode scale needs a linear curve; use ratio or channel"
        ))),
        ColourMode::Ferwerda if !matches!(curve, Curve::Ferwerda { .. }) => Err(Error::Config(
            format!("{op}: colour mode ferwerda is only for ferwerda96"),
        )),
        _ => Ok(()),
    }
}

/// Check a parameter is finite (and optionally positive).
pub(crate) fn finite(op: &str, what: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::Config(format!(
            "{op}: {what} must be finite, got {v}"
        )))
    }
}

/// Check a parameter (a contrast) is finite and > 1.
pub(crate) fn above_one(op: &str, what: &str, v: f64) -> Result<f64> {
    if v > 1.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(Error::Config(format!("{op}: {what} must be > 1, got {v}")))
    }
}

/// Check a parameter is finite and > 0.
pub(crate) fn positive(op: &str, what: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::Config(format!(
            "{op}: {what} must be a finite number > 0, got {v}"
        )))
    }
}

/// A xorshift64 stream of uniform f64 in [0, 1) for the unit tests' random images.
#[cfg(test)]
pub(crate) fn test_uniforms(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Units;

    /// The f32 kernels of `apply` agree with the f64 reference `map_pixel` to 1e-5 (the
    /// tolerance of the test vectors in `tests/it/tonemap_vectors.rs`) and on the clipped count,
    /// for every operator and colour mode, on pixels spanning 10 decades with zeros and
    /// saturated colours.
    #[test]
    fn apply_matches_map_pixel() {
        let mut rnd = test_uniforms(0x2545_f491_4f6c_dd1d);
        let (w, h) = (97, 61);
        let mut img = RadianceImage::new(w, h);
        img.meta.units = Units::AbsoluteCdM2;
        for p in img.rgb.iter_mut() {
            let l = 10f64.powf(-4.0 + 10.0 * rnd());
            *p = [0, 1, 2].map(|_| {
                let u = rnd();
                if u < 0.05 {
                    0.0
                } else {
                    (l * (0.02 + u)) as f32
                }
            });
        }
        img.rgb[5] = [0.0; 3];
        let stats = ImageStats::from_image(&img)
            .unwrap()
            .with_diffusors(&[10.0, 300.0]);
        let display = Display::default();
        let modes = [None, Some(ColourMode::Ratio), Some(ColourMode::Channel)];
        for name in ALL_OPERATOR_NAMES {
            for mode in modes {
                let params = Params {
                    colour_mode: mode,
                    ..Params::default()
                };
                let Ok(p) = by_name(name, &params).unwrap().prepare(&stats, &display) else {
                    continue;
                };
                let mut out = Vec::new();
                let rep = p.apply_into(&img, &mut out).unwrap();
                let mut clipped = 0usize;
                for (c, o) in img.rgb.iter().zip(&out) {
                    let (want, cl) = p.map_pixel(*c);
                    clipped += cl as usize;
                    for i in 0..3 {
                        assert!(
                            (o[i] - want[i]).abs() <= 1e-5,
                            "{name} {mode:?}: {c:?} → {o:?}, reference {want:?}"
                        );
                    }
                }
                let want = clipped as f64 / img.rgb.len() as f64;
                // Pixels within f32 rounding of a clip edge may count differently.
                assert!(
                    (rep.clipped_fraction - want).abs() <= 2e-3,
                    "{name} {mode:?}: clipped {} vs {want}",
                    rep.clipped_fraction
                );
            }
        }
    }
}
