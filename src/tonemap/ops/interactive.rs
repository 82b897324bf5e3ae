//! Interactive calibration [MATK96] (survey §2.2; docs/operators.md): clip to [s, e], `n = C/e`.

use crate::tonemap::{
    above_one, finite, ColourMode, Curve, Derived, Display, ImageStats, Prepared, Requires,
    ToneMapper,
};
use crate::{Error, Result};
use serde_json::json;

/// Interactive calibration of aperture and contrast.
#[derive(Debug, Clone, Copy)]
pub struct Interactive {
    /// Aperture a in log2 steps (+1 doubles the window: darker).
    pub aperture: f64,
    /// Contrast c > 1 (None: the display contrast).
    pub contrast: Option<f64>,
    /// Exponent x of the non-linear form (None: linear `n = C/e`).
    pub exponent: Option<f64>,
    /// With an exponent: the thesis' affine map of `C^x` onto [1/C_d, 1] (reconstructed from
    /// its text) instead of the survey's `n' = n^x`.
    pub thesis_affine: bool,
    /// Colour mode (default channel: each channel is clipped to [s, e]).
    pub colour_mode: ColourMode,
}

impl Default for Interactive {
    fn default() -> Self {
        Interactive {
            aperture: 0.0,
            contrast: None,
            exponent: None,
            thesis_affine: false,
            colour_mode: ColourMode::Channel,
        }
    }
}

impl ToneMapper for Interactive {
    fn name(&self) -> &'static str {
        "interactive"
    }
    fn requires(&self) -> Requires {
        Requires::DISPLAY
    }
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        let a = finite("interactive", "aperture", self.aperture)?;
        let c = above_one(
            self.name(),
            "contrast",
            self.contrast.unwrap_or(display.contrast),
        )?;
        let lave = stats.mean_luminance;
        // s and e are proportional to Lave: the same relative standard error.
        let rel = stats.mean_luminance_std_error.map(|se| se / lave);
        let s = (1.0 + a).exp2() * lave / (1.0 + c);
        let e = c * s;
        let curve = match self.exponent {
            None => Curve::Power {
                lo: s,
                hi: e,
                scale: 1.0 / e,
                exponent: 1.0,
                offset: 0.0,
            },
            Some(x) => {
                if !(x > 0.0 && x <= 1.0) {
                    return Err(Error::Config(format!(
                        "interactive: exponent must be in (0, 1], got {x}"
                    )));
                }
                if self.thesis_affine {
                    // The thesis' form, reconstructed from its text (its equation images are
                    // lost): n = u·C^x + v maps [s, e] onto [d_min, 1], d_min = 1/C_d.
                    let dmin = 1.0 / display.contrast;
                    let u = (1.0 - dmin) / (e.powf(x) - s.powf(x));
                    let v = 1.0 - u * e.powf(x);
                    Curve::Power {
                        lo: s,
                        hi: e,
                        scale: u,
                        exponent: x,
                        offset: v,
                    }
                } else {
                    // Survey: n' = (C/e)^x.
                    Curve::Power {
                        lo: s,
                        hi: e,
                        scale: e.powf(-x),
                        exponent: x,
                        offset: 0.0,
                    }
                }
            }
        };
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "aperture": a, "contrast": c, "exponent": self.exponent, "thesis_affine": self.thesis_affine }),
            vec![
                Derived::with_se("Lave", lave, "cd/m²", rel.map(|r| r * lave)),
                Derived::with_se("s", s, "cd/m²", rel.map(|r| r * s)),
                Derived::with_se("e", e, "cd/m²", rel.map(|r| r * e)),
            ],
        ))
    }
}
