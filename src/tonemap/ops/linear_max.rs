//! Linear max-to-1 and "largest non-self-emitting pixel to 1" (survey §2; docs/operators.md).
//!
//! Standard errors: none. Lmax is a maximum of noisy pixels, which has no delta-method
//! estimate, so every derived value's `std_error` is `None`; the `stability` command
//! measures its seed-to-seed spread.

use crate::tonemap::{ColourMode, Curve, Derived, Display, ImageStats, Prepared, ToneMapper};
use crate::Result;
use serde_json::json;

/// `n = C / Lmax`.
#[derive(Debug, Clone, Copy)]
pub struct LinearMax {
    /// Take Lmax over non-emitting pixels only (`emitter_fraction` = 0: no sample's first hit was an emitter).
    pub non_emitting: bool,
    /// Lmax = max luminance instead of max channel value (colour-hdri compat).
    pub max_of_luminance: bool,
    /// Colour mode (default scale).
    pub colour_mode: ColourMode,
}

impl Default for LinearMax {
    fn default() -> Self {
        LinearMax {
            non_emitting: false,
            max_of_luminance: false,
            colour_mode: ColourMode::Scale,
        }
    }
}

impl ToneMapper for LinearMax {
    fn name(&self) -> &'static str {
        if self.non_emitting {
            "linear-max-nonemitting"
        } else {
            "linear-max"
        }
    }
    fn derive(&self, stats: &ImageStats, _display: &Display) -> Result<Prepared> {
        let all = if self.max_of_luminance {
            stats.max_luminance
        } else {
            stats.max_component
        };
        let masked = if self.max_of_luminance {
            stats.max_luminance_non_emitting
        } else {
            stats.max_component_non_emitting
        };
        // Every pixel an emitter (or no mask): fall back to all pixels.
        let (lmax, fallback) = match (self.non_emitting, masked) {
            (true, Some(m)) if m > 0.0 => (m, false),
            (true, _) => (all, true),
            (false, _) => (all, false),
        };
        let curve = Curve::linear(1.0 / lmax);
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        let mut derived = vec![
            Derived::new("Lmax", lmax, "cd/m²"),
            Derived::new("sf", 1.0 / lmax, "1/(cd/m²)"),
        ];
        if self.non_emitting {
            derived.push(Derived::new(
                "emitter_pixels",
                stats.emitter_pixels as f64,
                "pixels",
            ));
            derived.push(Derived::new(
                "fell_back_to_all_pixels",
                fallback as u8 as f64,
                crate::tonemap::FLAG_UNIT,
            ));
        }
        Ok(prepared.with(
            json!({ "max_of": if self.max_of_luminance { "luminance" } else { "component" } }),
            derived,
        ))
    }
}
