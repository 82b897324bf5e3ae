//! Exponential mapping [FERS94] (survey §3.2; docs/operators.md): `n = 1 − exp(−L/Lave)`.

use crate::tonemap::{ColourMode, Curve, Derived, Display, ImageStats, Prepared, ToneMapper};
use crate::Result;
use serde_json::json;

/// Exponential mapping.
#[derive(Debug, Clone, Copy)]
pub struct Exponential {
    /// Use the log average (colour-hdri / HDR Toolbox) instead of the arithmetic mean (thesis).
    pub log_average: bool,
    /// Colour mode (default ratio).
    pub colour_mode: ColourMode,
}

impl Default for Exponential {
    fn default() -> Self {
        Exponential {
            log_average: false,
            colour_mode: ColourMode::Ratio,
        }
    }
}

impl ToneMapper for Exponential {
    fn name(&self) -> &'static str {
        "exponential"
    }
    fn derive(&self, stats: &ImageStats, _display: &Display) -> Result<Prepared> {
        let (lave, se) = if self.log_average {
            (stats.log_average, stats.log_average_std_error)
        } else {
            (stats.mean_luminance, stats.mean_luminance_std_error)
        };
        let curve = Curve::Exponential { lave };
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "lave_mode": if self.log_average { "log" } else { "arithmetic" } }),
            vec![Derived::with_se("Lave", lave, "cd/m²", se)],
        ))
    }
}
