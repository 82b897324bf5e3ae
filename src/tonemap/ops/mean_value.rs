//! Mean value mapping (survey §2.1; docs/operators.md): `n = clip(0.5·C/Lave)`.

use crate::tonemap::{ColourMode, Curve, Derived, Display, ImageStats, Prepared, ToneMapper};
use crate::{Error, Result};
use serde_json::json;

/// Mean value mapping.
#[derive(Debug, Clone, Copy)]
pub struct MeanValue {
    /// Average only `0 < Y < hot` (Radiance pfilt; hot from [`crate::tonemap::StatsOptions`]).
    pub hot: bool,
    /// Colour mode (default scale).
    pub colour_mode: ColourMode,
}

impl ToneMapper for MeanValue {
    fn name(&self) -> &'static str {
        "mean-value"
    }
    fn derive(&self, stats: &ImageStats, _display: &Display) -> Result<Prepared> {
        let (lave, se) = if self.hot {
            (
                stats.mean_luminance_below_hot,
                stats.mean_luminance_below_hot_std_error,
            )
        } else {
            (stats.mean_luminance, stats.mean_luminance_std_error)
        };
        if !(lave > 0.0) {
            return Err(Error::Config(format!(
                "mean-value: no pixel with 0 < Y < hot = {} cd/m²",
                stats.hot_cd_m2
            )));
        }
        let curve = Curve::linear(0.5 / lave);
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "hot_cd_m2": if self.hot { Some(stats.hot_cd_m2) } else { None } }),
            vec![
                Derived::with_se("Lave", lave, "cd/m²", se),
                Derived::with_se(
                    "sf",
                    0.5 / lave,
                    "1/(cd/m²)",
                    se.map(|e| 0.5 * e / (lave * lave)),
                ),
            ],
        ))
    }
}
