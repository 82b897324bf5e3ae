//! Interactive calibration (survey §2.2) as data: the parameter set a person chooses in
//! `tonemeter view`, saved as JSON and read back by `tonemeter tonemap --params`, plus a
//! [`Session`] that keeps an image and its statistics so each new parameter set maps
//! without recomputing them. No HTTP here: the server lives in the CLI.

use crate::image::RadianceImage;
use crate::tonemap::{self, ColourMode, Display, Encoding, ImageStats, Mapped, Params};
use crate::{Error, Result};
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
/// `None` fields take the operator's defaults (OPERATORS.md). Unknown keys are errors.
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

/// An image with its statistics, computed once; [`Session::map`] per parameter set.
pub struct Session {
    /// The image (cd/m² when absolute).
    pub image: RadianceImage,
    /// Its statistics (diffusors from the image metadata).
    pub stats: ImageStats,
}

impl Session {
    /// Compute the statistics of `image` (fails for empty, non-finite or black images).
    pub fn new(image: RadianceImage) -> Result<Self> {
        let stats = ImageStats::from_image(&image)?;
        stats.require_nonblack()?;
        Ok(Session { image, stats })
    }

    /// Map with `p` (validated first).
    pub fn map(&self, p: &ViewParams) -> Result<Mapped> {
        p.validate()?;
        tonemap::by_name(&p.op, &p.params()?)?
            .prepare(&self.stats, &p.display()?)?
            .apply(&self.image)
    }

    /// Map with `p` and encode to 8-bit RGB codes, exactly as the PNG writer does.
    pub fn map_rgb8(&self, p: &ViewParams) -> Result<(Mapped, Vec<u8>)> {
        let m = self.map(p)?;
        let bytes = crate::image::png::encode_rgb8(&m.display_linear, p.display()?.encoding);
        Ok((m, bytes))
    }

    /// The pixel luminance histogram regrouped into `bins` equal log2 bins between the
    /// smallest and largest non-empty bin: `(log2 of the lower edge in cd/m², log2 width,
    /// counts)`. Pixels with Y = 0 are left out.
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
        assert_eq!(h.iter().sum::<u64>(), 31);
        assert!(h[0] > 0 && h[49] > 0);
    }
}
