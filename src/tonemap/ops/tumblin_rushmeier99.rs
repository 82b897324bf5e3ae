//! Revised Tumblin–Rushmeier (Tumblin, Hodgins, Guenter 1999; docs/operators.md).

use crate::tonemap::{
    above_one, delta_se, positive, ColourMode, Curve, Derived, Display, ImageStats, Prepared,
    Requires, ToneMapper,
};
use crate::{Error, Result};
use serde_json::json;

/// γ(L) = 2.655 if L > 100 cd/m², else 1.855 + 0.4·log10(L + 2.3·10⁻⁵).
pub fn gamma(l: f64) -> f64 {
    if l > 100.0 {
        2.655
    } else {
        1.855 + 0.4 * (l + 2.3e-5).log10()
    }
}

/// Tumblin–Rushmeier 1999.
#[derive(Debug, Clone, Copy)]
pub struct TumblinRushmeier99 {
    /// Display contrast Cmax (default 100).
    pub cmax: f64,
    /// Display adaptation L_da, cd/m² (default 20).
    pub display_adaptation_cd_m2: f64,
    /// World adaptation override, cd/m² (default: the log average over Y > 1e-7 cd/m², which
    /// the test vectors use; colour-hdri's `exp(mean ln(L + 2.3e-5))` is not the default).
    pub adaptation_cd_m2: Option<f64>,
    /// Natural log in γ_wd (colour-hdri / HDR Toolbox / RenderPark) instead of log10.
    pub natural_log: bool,
    /// Colour mode (default ratio).
    pub colour_mode: ColourMode,
}

impl Default for TumblinRushmeier99 {
    fn default() -> Self {
        TumblinRushmeier99 {
            cmax: 100.0,
            display_adaptation_cd_m2: 20.0,
            adaptation_cd_m2: None,
            natural_log: false,
            colour_mode: ColourMode::Ratio,
        }
    }
}

impl ToneMapper for TumblinRushmeier99 {
    fn name(&self) -> &'static str {
        "tumblin-rushmeier99"
    }
    fn requires(&self) -> Requires {
        Requires::ABSOLUTE_UNITS_AND_DISPLAY
    }
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        above_one(self.name(), "Cmax", self.cmax)?;
        let lda = positive(
            self.name(),
            "display adaptation",
            self.display_adaptation_cd_m2,
        )?;
        let (lwa, se) = match self.adaptation_cd_m2 {
            Some(l) => (positive(self.name(), "world adaptation", l)?, None),
            None => (stats.log_average, stats.log_average_std_error),
        };
        if !(lwa > 0.0) {
            return Err(Error::Config(
                "tumblin-rushmeier99: world adaptation luminance is 0".into(),
            ));
        }
        let ldmax = display.max_luminance_cd_m2;
        let (gw, gd) = (gamma(lwa), gamma(lda));
        let log = if self.natural_log {
            lda.ln()
        } else {
            lda.log10()
        };
        let gwd_of = |l: f64| gamma(l) / (1.855 + 0.4 * log);
        let m_of = |l: f64| self.cmax.sqrt().powf(gwd_of(l) - 1.0);
        let gwd = gwd_of(lwa);
        let m = m_of(lwa);
        let r = gw / gd;
        // n = Lda·m·(Lw/Lwa)^r / Ldmax.
        let scale = lda * m * lwa.powf(-r) / ldmax;
        let curve = Curve::Power {
            lo: 0.0,
            hi: f64::INFINITY,
            scale,
            exponent: r,
            offset: 0.0,
        };
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "ldmax_cd_m2": ldmax, "cmax": self.cmax, "display_adaptation_cd_m2": lda,
                    "adaptation_cd_m2": self.adaptation_cd_m2, "log_base": if self.natural_log { "e" } else { "10" } }),
            vec![
                Derived::with_se("Lwa", lwa, "cd/m²", se),
                Derived::new("Lda", lda, "cd/m²"),
                Derived::with_se("gamma_w", gw, "1", delta_se(lwa, se, gamma)),
                Derived::new("gamma_d", gd, "1"),
                Derived::with_se("gamma_wd", gwd, "1", delta_se(lwa, se, gwd_of)),
                Derived::with_se("m", m, "1", delta_se(lwa, se, m_of)),
            ],
        ))
    }
}
