//! Incident light metering [NEUM97] (survey §2.4; docs/operators.md): `n = c_atm·(π/Ẽ)·C`.
//!
//! Deviation from the survey's text: the survey writes `n = m·L` with m the
//! median irradiance, which is dimensionally wrong; the thesis' intent is `m = π/Ẽ`
//! (a white Lambertian diffusor under Ẽ has luminance Ẽ/π and displays as 1).

use crate::tonemap::{
    positive, ColourMode, Curve, Derived, Display, ImageStats, Prepared, ToneMapper,
};
use crate::{Error, Result};
use serde_json::json;
use std::f64::consts::PI;

/// Incident light metering.
#[derive(Debug, Clone, Copy)]
pub struct Incident {
    /// Lighting-atmosphere factor c_atm (default 1).
    pub atmosphere: f64,
    /// Colour mode (default scale).
    pub colour_mode: ColourMode,
}

impl Default for Incident {
    fn default() -> Self {
        Incident {
            atmosphere: 1.0,
            colour_mode: ColourMode::Scale,
        }
    }
}

impl ToneMapper for Incident {
    fn name(&self) -> &'static str {
        "incident"
    }
    fn derive(&self, stats: &ImageStats, _display: &Display) -> Result<Prepared> {
        let catm = positive("incident", "atmosphere", self.atmosphere)?;
        let e = stats.median_diffusor_lux.ok_or_else(|| {
            Error::Config("incident needs diffusor illuminances: render with diffusors or pass --diffusors FILE.json".into())
        })?;
        if !(e > 0.0 && e.is_finite()) {
            return Err(Error::Config(format!(
                "incident: median diffusor illuminance must be > 0 lux, got {e}"
            )));
        }
        let m = PI / e;
        // m = π/Ẽ: SE(m) = m·SE(Ẽ)/Ẽ.
        let se_e = stats.median_diffusor_std_error_lux;
        let rel = se_e.map(|s| s / e);
        let curve = Curve::linear(catm * m);
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "atmosphere": catm, "diffusors": stats.diffusors_lux.len() }),
            vec![
                Derived::with_se("E_median", e, "lux", se_e),
                Derived::with_se("white_luminance", e / PI, "cd/m²", rel.map(|r| r * e / PI)),
                Derived::with_se("m", m, "1/(cd/m²)", rel.map(|r| r * m)),
                Derived::with_se("sf", catm * m, "1/(cd/m²)", rel.map(|r| r * catm * m)),
            ],
        ))
    }
}
