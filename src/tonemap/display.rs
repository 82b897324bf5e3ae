//! The display model (docs/operators.md; Radiance pcond's `ldmax`/`lddyn`). The encodings
//! themselves are colour science and live in [`crate::color`]; they are re-exported here on
//! purpose, since a display is described by its encoding.

use serde::Serialize;

pub use crate::color::{encode, encode_8bit, Encoding};

/// A display: maximum luminance, contrast (dynamic range) and encoding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Display {
    /// Luminance of n = 1, cd/m² (default 100).
    pub max_luminance_cd_m2: f64,
    /// Dynamic range Lmax/Lmin of the display (default 50, a CRT).
    pub contrast: f64,
    /// Encoding applied after tone mapping.
    pub encoding: Encoding,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            max_luminance_cd_m2: 100.0,
            contrast: 50.0,
            encoding: Encoding::Srgb,
        }
    }
}

impl Display {
    /// Check the display parameters.
    pub fn validate(&self) -> crate::Result<()> {
        if !(self.max_luminance_cd_m2 > 0.0 && self.max_luminance_cd_m2.is_finite()) {
            return Err(crate::Error::Config(format!(
                "display maximum luminance must be > 0 cd/m², got {}",
                self.max_luminance_cd_m2
            )));
        }
        if !(self.contrast > 1.0 && self.contrast.is_finite()) {
            return Err(crate::Error::Config(format!(
                "display contrast must be > 1, got {}",
                self.contrast
            )));
        }
        if let Encoding::Gamma(g) = self.encoding {
            if !(g > 0.0 && g.is_finite()) {
                return Err(crate::Error::Config(format!(
                    "display gamma must be > 0, got {g}"
                )));
            }
        }
        Ok(())
    }

    /// Encode one linear display value (clipped to [0, 1] first) to the code value V ∈ [0, 1].
    #[inline]
    pub fn encode(&self, n: f32) -> f32 {
        encode(self.encoding, n)
    }

    /// 8-bit code `round(255 V)`.
    #[inline]
    pub fn encode_8bit(&self, n: f32) -> u8 {
        encode_8bit(self.encoding, n)
    }
}
