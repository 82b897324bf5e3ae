//! Tumblin & Rushmeier 1993 (survey §3.3; docs/operators.md): Stevens brightness model,
//! lamberts inside.
//!
//! `Ld = Lw^(αw/αd)·10^((βw − βd)/αd)` (all in lamberts, 1 cd/m² = π·10⁻⁴ L); we return
//! `n_lin = Ld/Ldmax − 1/Cmax` clipped — the survey's `^(1/γd)` is the display encoding.
//! α, β depend on the adaptation luminances, not on the pixel (the survey's "depending on
//! L" is loose).

use crate::tonemap::{
    above_one, delta_se, positive, ColourMode, Curve, Derived, Display, ImageStats, Prepared,
    Requires, ToneMapper,
};
use crate::{Error, Result};
use serde_json::json;

/// cd/m² → lamberts.
pub const LAMBERTS_PER_CD_M2: f64 = std::f64::consts::PI * 1e-4;

/// Stevens α(La), La in cd/m² (converted to lamberts inside).
pub fn alpha(la_cd_m2: f64) -> f64 {
    0.4 * (la_cd_m2 * LAMBERTS_PER_CD_M2).log10() + 2.92
}

/// Stevens β(La), La in cd/m² (converted to lamberts inside).
pub fn beta(la_cd_m2: f64) -> f64 {
    let x = (la_cd_m2 * LAMBERTS_PER_CD_M2).log10();
    -0.4 * x * x - 2.584 * x + 2.0208
}

/// Tumblin & Rushmeier 1993.
#[derive(Debug, Clone, Copy)]
pub struct TumblinRushmeier93 {
    /// Display contrast Cmax (default 100; its own parameter, not the display contrast).
    pub cmax: f64,
    /// Display adaptation L_da override, cd/m² (default Ldmax/sqrt(Cmax); tumblin.cal: Ldmax).
    pub display_adaptation_cd_m2: Option<f64>,
    /// World adaptation L_wa override, cd/m² (default 10^0.84 × log average;
    /// tumblin.cal: 10^0.84 × pfilt mean).
    pub adaptation_cd_m2: Option<f64>,
    /// tumblin.cal variant: L_da = Ldmax, no 1/Cmax term, pfilt-mean adaptation.
    pub tumblin_cal: bool,
    /// Colour mode (default channel, as the survey says; tumblin.cal itself is ratio).
    pub colour_mode: ColourMode,
}

impl Default for TumblinRushmeier93 {
    fn default() -> Self {
        TumblinRushmeier93 {
            cmax: 100.0,
            display_adaptation_cd_m2: None,
            adaptation_cd_m2: None,
            tumblin_cal: false,
            colour_mode: ColourMode::Channel,
        }
    }
}

impl ToneMapper for TumblinRushmeier93 {
    fn name(&self) -> &'static str {
        "tumblin-rushmeier93"
    }
    fn requires(&self) -> Requires {
        Requires::ABSOLUTE_UNITS_AND_DISPLAY
    }
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        let cmax = above_one(self.name(), "Cmax", self.cmax)?;
        let ldmax = display.max_luminance_cd_m2;
        let lda = match self.display_adaptation_cd_m2 {
            Some(l) => positive(self.name(), "display adaptation", l)?,
            None if self.tumblin_cal => ldmax,
            None => ldmax / cmax.sqrt(),
        };
        let k84 = 10f64.powf(0.84);
        let (lwa, se) = match self.adaptation_cd_m2 {
            Some(l) => (positive(self.name(), "world adaptation", l)?, None),
            // tumblin.cal: AL = 0.5/le·10^.84 — pfilt's mean (0 < Y < hot).
            None if self.tumblin_cal => (
                k84 * stats.mean_luminance_below_hot,
                stats.mean_luminance_below_hot_std_error.map(|s| k84 * s),
            ),
            None => (
                k84 * stats.log_average,
                stats.log_average_std_error.map(|s| k84 * s),
            ),
        };
        if !(lwa > 0.0) {
            return Err(Error::Config(
                "tumblin-rushmeier93: world adaptation luminance is 0".into(),
            ));
        }
        let (aw, bw, ad, bd) = (alpha(lwa), beta(lwa), alpha(lda), beta(lda));
        let r = aw / ad;
        // Ld[cd/m²] = (L·λ)^r·10^((βw−βd)/αd)/λ, λ = lamberts per cd/m²; n = Ld/Ldmax − 1/Cmax.
        let scale = LAMBERTS_PER_CD_M2.powf(r - 1.0) * 10f64.powf((bw - bd) / ad) / ldmax;
        let offset = if self.tumblin_cal { 0.0 } else { -1.0 / cmax };
        let curve = Curve::Power {
            lo: 0.0,
            hi: f64::INFINITY,
            scale,
            exponent: r,
            offset,
        };
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "ldmax_cd_m2": ldmax, "cmax": cmax, "tumblin_cal": self.tumblin_cal,
                    "display_adaptation_cd_m2": self.display_adaptation_cd_m2, "adaptation_cd_m2": self.adaptation_cd_m2 }),
            vec![
                Derived::with_se("Lwa", lwa, "cd/m²", se),
                Derived::new("Lda", lda, "cd/m²"),
                Derived::with_se("alpha_w", aw, "1", delta_se(lwa, se, alpha)),
                Derived::with_se("beta_w", bw, "1", delta_se(lwa, se, beta)),
                Derived::new("alpha_d", ad, "1"),
                Derived::new("beta_d", bd, "1"),
                Derived::with_se("exponent", r, "1", delta_se(lwa, se, |l| alpha(l) / ad)),
            ],
        ))
    }
}
