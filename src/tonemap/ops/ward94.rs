//! Ward 1994 contrast-based scalefactor (survey §2.5; docs/operators.md).
//!
//! Deviation from the survey's printed formula: `(Ldmax/2)` must be
//! `(Ldmax/2)^0.4`, as in Ward's Radiance `sf.cal`.

use crate::tonemap::{
    delta_se, positive, ColourMode, Curve, Derived, Display, ImageStats, Prepared, Requires,
    ToneMapper,
};
use crate::{Error, Result};
use serde_json::json;

/// Ward's contrast-based scalefactor `sf = (1/Ldmax)·[(1.219 + (Ldmax/2)^0.4)/(1.219 + Lwa^0.4)]^2.5`.
#[derive(Debug, Clone, Copy)]
pub struct Ward94 {
    /// World adaptation override, cd/m² (default: log average).
    pub adaptation_cd_m2: Option<f64>,
    /// Colour mode (default scale).
    pub colour_mode: ColourMode,
}

impl Default for Ward94 {
    fn default() -> Self {
        Ward94 {
            adaptation_cd_m2: None,
            colour_mode: ColourMode::Scale,
        }
    }
}

/// Ward's scalefactor for display maximum `ldmax` and world adaptation `lwa` (cd/m²).
pub fn scalefactor(ldmax: f64, lwa: f64) -> f64 {
    (1.0 / ldmax) * ((1.219 + (ldmax / 2.0).powf(0.4)) / (1.219 + lwa.powf(0.4))).powf(2.5)
}

impl ToneMapper for Ward94 {
    fn name(&self) -> &'static str {
        "ward94"
    }
    fn requires(&self) -> Requires {
        Requires::ABSOLUTE_UNITS_AND_DISPLAY
    }
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        let (lwa, se) = match self.adaptation_cd_m2 {
            Some(l) => (positive("ward94", "adaptation luminance", l)?, None),
            None => (stats.log_average, stats.log_average_std_error),
        };
        if !(lwa > 0.0) {
            return Err(Error::Config("ward94: log average luminance is 0".into()));
        }
        let ldmax = display.max_luminance_cd_m2;
        let sf = scalefactor(ldmax, lwa);
        let curve = Curve::linear(sf);
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "ldmax_cd_m2": ldmax, "adaptation_cd_m2": self.adaptation_cd_m2 }),
            vec![
                Derived::with_se("Lwa", lwa, "cd/m²", se),
                Derived::with_se(
                    "sf",
                    sf,
                    "1/(cd/m²)",
                    delta_se(lwa, se, |l| scalefactor(ldmax, l)),
                ),
            ],
        ))
    }
}
